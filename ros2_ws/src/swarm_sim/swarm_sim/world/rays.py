"""The 16 proximity sensors of the paper (section 2.1.1, Table 1), as ray casts.

Each robot carries 16 range sensors at the angles of Table 1 relative to its heading
(-7pi/8 ... pi in steps of pi/8; sensor 8 looks straight ahead). A ray returns the distance from
the robot's centre to the first wall cell or other robot's disc within the maximum range S_R,
and +inf when nothing is in range (REP 117). Walls are exact grid traversals (Amanatides-Woo);
discs are exact ray-circle intersections.

:func:`cast_rays` runs a compiled kernel over the rays and the nearby discs only;
:func:`cast_rays_loop` is the plain per-ray reference (pure Python, every pair) it is tested
against.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, sin
from swarm_pso_apf.geometry import SENSOR_ANGLES

from swarm_sim.world.maps import OccupancyMap
from swarm_sim.world.ray_kernels import cast_rays_kernel
from swarm_sim.world.spatial import near_pairs, row_starts

__all__ = ['cast_rays', 'cast_rays_loop', 'ray_pairs']


_EPS = 1e-12


def ray_pairs(poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float
              ) -> tuple[float, NDArray[np.intp]]:
    """(reach, pairs): every pair of robots (both directions, sorted) whose centres are within
    ``max_range`` plus the largest radius, the only discs a robot's rays can return."""
    reach = max_range + float(np.max(radii, initial=0.0)) + 1e-9
    return reach, near_pairs(np.asarray(poses)[:, :2], reach)


def cast_rays(grid: OccupancyMap, poses: NDArray[np.float64], radii: NDArray[np.float64],
              max_range: float, others: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
    """Noise-free ranges of every robot's 16 sensors, (N, 16) (m), +inf for no return.

    Args:
        grid: the map.
        poses: (N, 3) ground-truth poses (x, y, theta) (m, m, rad).
        radii: (N,) robot radii (m); other robots are seen as discs of these radii.
        max_range: S_R, the sensors' maximum range (m), measured from the robot's centre.
        others: optional (P, 2) pairs (i, j): robot i's rays test robot j's disc. ``None``
            takes the pairs a spatial index finds within ``max_range`` plus the largest
            radius; no disc farther away can return a range, so the result is the same as
            testing every pair.

    Compiled (:func:`swarm_sim.world.ray_kernels.cast_rays_kernel`): per ray, an exact grid
    traversal and an exact ray-circle test against the nearby discs.
    """
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    n = len(poses)
    if others is None:
        others = ray_pairs(poses, radii, max_range)[1]
    else:
        others = np.asarray(others, dtype=np.intp).reshape(-1, 2)
        others = others[np.lexsort((others[:, 1], others[:, 0]))]
    first = row_starts(others[:, 0], n)
    return cast_rays_kernel(*grid.kernel_args, poses, np.asarray(radii, dtype=np.float64),
                            float(max_range), SENSOR_ANGLES, first,
                            np.ascontiguousarray(others[:, 1]))


def cast_rays_loop(grid: OccupancyMap, poses: NDArray[np.float64], radii: NDArray[np.float64],
                   max_range: float) -> NDArray[np.float64]:
    """The plain per-robot, per-ray reference for :func:`cast_rays` (slow; for tests)."""
    n = len(poses)
    res = grid.resolution
    rows, cols = grid.shape
    out = np.full((n, 16), np.inf)
    for r in range(n):
        x0, y0, theta = (float(v) for v in poses[r])
        for s in range(16):
            a = theta + float(SENSOR_ANGLES[s])
            dx, dy = cos(a), sin(a)
            best = math.inf
            # Walls: visit cells in order along the ray.
            gx, gy = (x0 - grid.origin[0]) / res, (y0 - grid.origin[1]) / res
            cx, cy = math.floor(gx), math.floor(gy)
            sx, sy = (1 if dx >= 0 else -1), (1 if dy >= 0 else -1)
            tdx = res / abs(dx) if abs(dx) > _EPS else math.inf
            tdy = res / abs(dy) if abs(dy) > _EPS else math.inf
            tx = ((cx + 1 - gx) if sx > 0 else (gx - cx)) * tdx
            ty = ((cy + 1 - gy) if sy > 0 else (gy - cy)) * tdy
            t = 0.0
            while t <= max_range:
                blocked = not (0 <= cx < cols and 0 <= cy < rows) or bool(grid.occupied[cy, cx])
                if blocked:
                    best = t
                    break
                if tx < ty:
                    t, cx, tx = tx, cx + sx, tx + tdx
                else:
                    t, cy, ty = ty, cy + sy, ty + tdy
            # Other robots' discs.
            for o in range(n):
                if o == r:
                    continue
                ox, oy = float(poses[o, 0]) - x0, float(poses[o, 1]) - y0
                rad = float(radii[o])
                proj = ox * dx + oy * dy
                d2 = ox * ox + oy * oy
                if d2 <= rad * rad:
                    best = 0.0
                    continue
                disc = proj * proj - (d2 - rad * rad)
                if disc >= 0 and proj >= 0:
                    best = min(best, proj - math.sqrt(disc))
            out[r, s] = best if best <= max_range else math.inf
    return out
