"""The 16 proximity sensors of the paper (section 2.1.1, Table 1), as ray casts.

Each robot carries 16 range sensors at the angles of Table 1 relative to its heading
(-7pi/8 ... pi in steps of pi/8; sensor 8 looks straight ahead). A ray returns the distance from
the robot's centre to the first wall cell or other robot's disc within the maximum range S_R,
and +inf when nothing is in range (REP 117). Walls are exact grid traversals (Amanatides-Woo);
discs are exact ray-circle intersections.

:func:`cast_rays` is vectorised over robots and rays; :func:`cast_rays_loop` is the plain
per-ray reference it is tested against.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from swarm_pso_apf.apf import SENSOR_ANGLES

from swarm_sim.maps import OccupancyMap

__all__ = ['SENSOR_ANGLES', 'add_range_noise', 'cast_rays', 'cast_rays_loop', 'sensor_angles']


_EPS = 1e-12


def sensor_angles(headings: NDArray[np.float64]) -> NDArray[np.float64]:
    """World-frame direction of each sensor, (N, 16) from headings (N,) (rad)."""
    return headings[:, None] + SENSOR_ANGLES[None, :]


def _wall_distance(grid: OccupancyMap, origins: NDArray[np.float64], dirs: NDArray[np.float64],
                   max_range: float) -> NDArray[np.float64]:
    """Distance along each ray (M,) to the first blocked cell, inf beyond ``max_range``.

    Args:
        origins: (M, 2) ray starts (m). A start inside a blocked cell gives 0.
        dirs: (M, 2) unit directions.
    """
    res = grid.resolution
    rows, cols = grid.shape
    local = (origins - np.asarray(grid.origin)) / res  # in cells
    cell = np.floor(local).astype(np.intp)
    step = np.where(dirs >= 0, 1, -1).astype(np.intp)
    with np.errstate(divide='ignore'):
        inv = np.where(np.abs(dirs) > _EPS, 1.0 / np.abs(dirs), np.inf)
    frac = np.where(step > 0, cell + 1 - local, local - cell)
    with np.errstate(invalid='ignore'):
        # distance to the next x / y cell boundary (m); never for a ray parallel to that axis
        t_max = np.where(np.isinf(inv), np.inf, frac * inv * res)
    t_delta = inv * res
    out = np.full(len(origins), np.inf)
    active = np.ones(len(origins), dtype=bool)
    t_now = np.zeros(len(origins))
    # Each iteration moves every active ray into its next cell.
    limit = 2 * (math.ceil(max_range / res) + 2)
    for _ in range(limit + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        c = cell[idx]
        inside = (c[:, 0] >= 0) & (c[:, 0] < cols) & (c[:, 1] >= 0) & (c[:, 1] < rows)
        blocked = np.ones(idx.size, dtype=bool)
        blocked[inside] = grid.occupied[c[inside, 1], c[inside, 0]]
        hit = blocked & (t_now[idx] <= max_range)
        out[idx[hit]] = t_now[idx[hit]]
        done = blocked | (t_now[idx] > max_range)
        active[idx[done]] = False
        idx = idx[~done]
        tm = t_max[idx]
        along_x = tm[:, 0] < tm[:, 1]
        axis = np.where(along_x, 0, 1)
        t_now[idx] = tm[np.arange(idx.size), axis]
        cell[idx, axis] += step[idx, axis]
        t_max[idx, axis] += t_delta[idx, axis]
    return out


def _disc_distance(origins: NDArray[np.float64], dirs: NDArray[np.float64],
                   centres: NDArray[np.float64], radii: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
    """Distance along rays (..., 2) to discs (..., 2) broadcast together; inf on a miss.

    A ray starting inside a disc gets 0 (contact).
    """
    rel = centres - origins
    proj = np.sum(rel * dirs, axis=-1)
    dist2 = np.sum(rel * rel, axis=-1)
    disc = proj * proj - (dist2 - radii * radii)
    with np.errstate(invalid='ignore'):
        t = proj - np.sqrt(np.maximum(disc, 0.0))
    t = np.where(dist2 <= radii * radii, 0.0, t)
    return np.where((disc >= 0) & (proj >= 0) | (dist2 <= radii * radii), t, np.inf)


def cast_rays(grid: OccupancyMap, poses: NDArray[np.float64], radii: NDArray[np.float64],
              max_range: float, others: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
    """Noise-free ranges of every robot's 16 sensors, (N, 16) (m), +inf for no return.

    Args:
        grid: the map.
        poses: (N, 3) ground-truth poses (x, y, theta) (m, m, rad).
        radii: (N,) robot radii (m); other robots are seen as discs of these radii.
        max_range: S_R, the sensors' maximum range (m), measured from the robot's centre.
        others: optional (P, 2) pairs (i, j): robot i's rays test robot j's disc. ``None``
            tests every pair (O(N^2)); a spatial index passes only nearby pairs.
    """
    n = len(poses)
    angles = sensor_angles(poses[:, 2])
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (N, 16, 2)
    starts = np.broadcast_to(poses[:, None, :2], (n, 16, 2))
    walls = _wall_distance(grid, starts.reshape(-1, 2), dirs.reshape(-1, 2), max_range)
    ranges = walls.reshape(n, 16)
    if n > 1:
        if others is None:
            i, j = np.nonzero(~np.eye(n, dtype=bool))
        else:
            i, j = others[:, 0], others[:, 1]
        if i.size:
            t = _disc_distance(poses[i, None, :2], dirs[i], poses[j, None, :2], radii[j, None])
            best = np.full((n, 16), np.inf)
            np.minimum.at(best, i, t)
            ranges = np.minimum(ranges, best)
    return np.where(ranges <= max_range, ranges, np.inf)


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
            dx, dy = math.cos(a), math.sin(a)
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


def add_range_noise(ranges: NDArray[np.float64], noise: NDArray[np.float64], std: float,
                    max_range: float) -> NDArray[np.float64]:
    """Add Gaussian range noise (std in m) to finite returns; keep them in [0, max_range].

    ``noise`` holds standard-normal draws of the same shape as ``ranges``.
    """
    noisy = np.clip(ranges + std * noise, 0.0, max_range)
    return np.where(np.isfinite(ranges), noisy, np.inf)
