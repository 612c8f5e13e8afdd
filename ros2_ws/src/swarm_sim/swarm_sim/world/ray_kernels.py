"""The 16 proximity rays of every robot, compiled: exact grid traversal against the walls and
the other robots' discs, Gaussian noise, clipping. Map arguments: see
:mod:`swarm_sim.world.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, sin
from swarm_pso_apf.compiled import twins
from swarm_pso_apf.keyed_random import normal_picked_kernel

from swarm_sim.world.grid_kernels import ray_wall
from swarm_sim.world.spatial import grouped_pairs

__all__ = ['cast_rays_kernel', 'cast_rays_parallel', 'cast_rays_serial', 'noisy_range_one',
           'observe_rays_kernel', 'sense_rays_kernel']


@njit(cache=True)
def _cast_robot(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
                angles: NDArray[np.float64], first: NDArray[np.intp], others: NDArray[np.intp],
                r: int, out: NDArray[np.float64]) -> None:
    """Robot r's ranges into ``out[r]``: walls and the discs of ``others[first[r]:first[r+1]]``."""
    x0, y0, theta = poses[r, 0], poses[r, 1], poses[r, 2]
    for s in range(angles.shape[0]):
        a = theta + angles[s]
        dx, dy = cos(a), sin(a)
        best = ray_wall(occ, ox, oy, res, x0, y0, dx, dy, max_range)
        for p in range(first[r], first[r + 1]):
            o = others[p]
            qx, qy = poses[o, 0] - x0, poses[o, 1] - y0
            rad = radii[o]
            d2 = qx * qx + qy * qy
            if d2 <= rad * rad:
                best = 0.0
                continue
            proj = qx * dx + qy * dy
            disc = proj * proj - (d2 - rad * rad)
            if disc >= 0.0 and proj >= 0.0:
                best = min(best, proj - math.sqrt(disc))
        out[r, s] = best if best <= max_range else math.inf


@njit(cache=True)
def cast_rays_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                     poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
                     angles: NDArray[np.float64], first: NDArray[np.intp],
                     others: NDArray[np.intp]) -> NDArray[np.float64]:
    """(N, 16) ranges: walls and the discs of the robots ``others[first[i]:first[i + 1]]``."""
    out = np.empty((poses.shape[0], angles.shape[0]))
    for r in range(poses.shape[0]):
        _cast_robot(occ, ox, oy, res, poses, radii, max_range, angles, first, others, r, out)
    return out


@njit(cache=True)
def noisy_range_one(clean: float, noise: float, std: float, max_range: float) -> float:
    """A return with Gaussian noise (``noise`` standard normal, ``std`` in m), kept in
    [0, max_range]; no return (+inf) stays none."""
    if not math.isfinite(clean):
        return math.inf
    return min(max(clean + std * noise, 0.0), max_range)


def _cast_rays(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
               poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
               angles: NDArray[np.float64], pairs: NDArray[np.intp]) -> NDArray[np.float64]:
    """Every robot's 16 clean ranges: :func:`_cast_robot` against the discs of ``pairs``
    (sorted (i, j): robot i's rays test robot j)."""
    n = poses.shape[0]
    first = np.zeros(n + 1, dtype=np.intp)
    for p in range(len(pairs)):
        first[pairs[p, 0] + 1] += 1
    for i in range(n):
        first[i + 1] += first[i]
    others = pairs[:, 1].copy()
    out = np.empty((n, angles.shape[0]))
    for r in prange(n):
        _cast_robot(occ, ox, oy, res, poses, radii, max_range, angles, first, others, r, out)
    return out


#: :func:`_cast_rays` on one core and on all (:mod:`swarm_pso_apf.compiled`).
cast_rays_serial, cast_rays_parallel = twins(_cast_rays)


@njit(cache=True)
def sense_rays_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                      poses: NDArray[np.float64], radii: NDArray[np.float64], max_range: float,
                      angles: NDArray[np.float64], pairs: NDArray[np.intp],
                      seed: NDArray[np.uint64], robots: NDArray[np.uint64],
                      step: NDArray[np.uint64], stream: NDArray[np.uint64], std: float,
                      parallel: bool) -> NDArray[np.float64]:
    """Every robot's 16 noisy ranges (the world's sensing of a step): :func:`_cast_rays`,
    then :func:`noisy_range_one` with the keyed standard-normal noise of each ray (``stream``,
    draw j of robot i's key: ``normal_kernel(seed, robots, step, stream, 16)[i, j]``), drawn
    for the rays that return only (a ray with no return has none)."""
    if parallel:
        out = cast_rays_parallel(occ, ox, oy, res, poses, radii, max_range, angles, pairs)
    else:
        out = cast_rays_serial(occ, ox, oy, res, poses, radii, max_range, angles, pairs)
    n, m = out.shape
    count = 0
    for i in range(n):
        for j in range(m):
            if math.isfinite(out[i, j]):
                count += 1
            else:
                out[i, j] = math.inf
    rows, cols = np.empty(count, dtype=np.intp), np.empty(count, dtype=np.intp)
    k = 0
    for i in range(n):
        for j in range(m):
            if math.isfinite(out[i, j]):
                rows[k], cols[k] = i, j
                k += 1
    noise = normal_picked_kernel(seed, robots, step, stream[0], m, rows, cols, parallel)
    for p in range(count):
        i, j = rows[p], cols[p]
        out[i, j] = noisy_range_one(out[i, j], noise[p], std, max_range)
    return out


@njit(cache=True)
def observe_rays_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                        poses: NDArray[np.float64], radii: NDArray[np.float64],
                        max_range: float, angles: NDArray[np.float64],
                        seed: NDArray[np.uint64], robots: NDArray[np.uint64],
                        step: NDArray[np.uint64], stream: NDArray[np.uint64], std: float,
                        parallel: bool, runs: NDArray[np.intp]
                        ) -> tuple[float, NDArray[np.intp], NDArray[np.float64]]:
    """A step's rays in one call (:meth:`swarm_sim.sim.world.World.observe`): the pairs of
    robots whose discs the rays can return (:func:`swarm_sim.world.rays.ray_pairs`: within
    ``max_range`` plus the largest radius, within each run ``runs[g]:runs[g + 1]``), the keyed
    standard-normal noise of the rays (``stream``), and :func:`sense_rays_kernel`. Returns (reach,
    pairs, ranges)."""
    widest = 0.0  # np.max(radii, initial=0.0)
    for r in radii:
        if r > widest or math.isnan(r):
            widest = r
    reach = max_range + widest + 1e-9
    points = np.ascontiguousarray(poses[:, :2])
    pairs = grouped_pairs(points, points, reach, True, runs, runs)
    return reach, pairs, sense_rays_kernel(occ, ox, oy, res, poses, radii, max_range, angles,
                                           pairs, seed, robots, step, stream, std, parallel)
