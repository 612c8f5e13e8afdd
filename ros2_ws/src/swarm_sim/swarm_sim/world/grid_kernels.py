"""Compiled loops on the occupancy grid: a robot's clearance and contact with the walls, the
exact traversal of a segment's cells, and the walls a segment crosses (the RF tag's wall
loss). Map arguments: see :mod:`swarm_sim.world.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import hypot
from swarm_pso_apf.geometry import hypot_against

__all__ = ['wall_distance_kernel', 'walls_crossed_kernel']


EPS = 1e-12


@njit(cache=True)
def _blocked(occ: NDArray[np.bool_], row: int, col: int) -> bool:
    rows, cols = occ.shape
    return not (0 <= row < rows and 0 <= col < cols) or occ[row, col]


@njit(cache=True)
def _clearance(occ: NDArray[np.bool_], ox: float, oy: float, res: float, px: float, py: float,
               reach: float) -> float:
    """Distance from (px, py) to the nearest blocked cell (a square), inf beyond ``reach``."""
    cells = math.ceil(reach / res) + 1
    row0 = math.floor((py - oy) / res)
    col0 = math.floor((px - ox) / res)
    best = math.inf
    for row in range(row0 - cells, row0 + cells + 1):
        for col in range(col0 - cells, col0 + cells + 1):
            if not _blocked(occ, row, col):
                continue
            x0 = ox + col * res
            y0 = oy + row * res
            dx = max(max(x0 - px, 0.0), px - (x0 + res))
            dy = max(max(y0 - py, 0.0), py - (y0 + res))
            d = hypot(dx, dy)
            if d < best:
                best = d
    return best if best <= reach else math.inf


@njit(cache=True)
def touches(occ: NDArray[np.bool_], ox: float, oy: float, res: float, px: float, py: float,
             reach: float, limit: float) -> bool:
    """``_clearance(occ, ox, oy, res, px, py, reach) < limit`` for ``limit <= reach``, exactly
    (the same cells, the same distances), but done at the first cell nearer than ``limit``,
    and a cell farther than ``limit`` along x or y alone, or clearly nearer or farther, costs no
    hypot (:func:`~swarm_pso_apf.geometry.hypot_against`)."""
    cells = math.ceil(reach / res) + 1
    row0 = math.floor((py - oy) / res)
    col0 = math.floor((px - ox) / res)
    for row in range(row0 - cells, row0 + cells + 1):
        y0 = oy + row * res
        dy = max(max(y0 - py, 0.0), py - (y0 + res))
        if dy >= limit:
            continue
        for col in range(col0 - cells, col0 + cells + 1):
            if not _blocked(occ, row, col):
                continue
            x0 = ox + col * res
            dx = max(max(x0 - px, 0.0), px - (x0 + res))
            if dx < limit and hypot_against(dx, dy, limit) < limit:
                return True
    return False


@njit(cache=True)
def wall_distance_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                         centres: NDArray[np.float64], reach: float) -> NDArray[np.float64]:
    """(N,) clearance of each centre (N, 2) within ``reach``, inf beyond."""
    out = np.empty(centres.shape[0])
    for i in range(centres.shape[0]):
        out[i] = _clearance(occ, ox, oy, res, centres[i, 0], centres[i, 1], reach)
    return out


@njit(cache=True)
def _traversal(ox: float, oy: float, res: float, x0: float, y0: float, dx: float, dy: float
               ) -> tuple[int, int, int, int, float, float, float, float]:
    """Start of an exact grid traversal (Amanatides-Woo) from (x0, y0) along the unit (dx, dy):
    the cell (col, row), the steps (+-1), the distance between x and y cell borders, and the
    distance to the first x and y border."""
    gx, gy = (x0 - ox) / res, (y0 - oy) / res
    cx, cy = math.floor(gx), math.floor(gy)
    sx = 1 if dx >= 0 else -1
    sy = 1 if dy >= 0 else -1
    tdx = res / abs(dx) if abs(dx) > EPS else math.inf
    tdy = res / abs(dy) if abs(dy) > EPS else math.inf
    tx = ((cx + 1 - gx) if sx > 0 else (gx - cx)) * tdx if tdx < math.inf else math.inf
    ty = ((cy + 1 - gy) if sy > 0 else (gy - cy)) * tdy if tdy < math.inf else math.inf
    return cx, cy, sx, sy, tdx, tdy, tx, ty


@njit(cache=True)
def ray_wall(occ: NDArray[np.bool_], ox: float, oy: float, res: float, x0: float, y0: float,
              dx: float, dy: float, max_range: float) -> float:
    """Distance along a ray to the first blocked cell (Amanatides-Woo), inf beyond range."""
    cx, cy, sx, sy, tdx, tdy, tx, ty = _traversal(ox, oy, res, x0, y0, dx, dy)
    t = 0.0
    while t <= max_range:
        if _blocked(occ, cy, cx):
            return t
        if tx < ty:
            t = tx
            cx += sx
            tx += tdx
        else:
            t = ty
            cy += sy
            ty += tdy
    return math.inf


@njit(cache=True)
def walls_crossed_kernel(occ: NDArray[np.bool_], ox: float, oy: float, res: float,
                         start: NDArray[np.float64], end: NDArray[np.float64]) -> NDArray[np.intp]:
    """(P,) walls on each segment start[p] -> end[p] (P, 2): the runs of blocked cells that the
    segment passes through (every cell it touches, exactly), counted when it enters one; a
    segment that starts in a blocked cell counts that run too."""
    out = np.zeros(start.shape[0], dtype=np.intp)
    for p in range(start.shape[0]):
        out[p] = walls_on(occ, ox, oy, res, start[p, 0], start[p, 1], end[p, 0], end[p, 1])
    return out


@njit(cache=True)
def walls_on(occ: NDArray[np.bool_], ox: float, oy: float, res: float, x0: float, y0: float,
              x1: float, y1: float) -> int:
    """The walls on the segment (x0, y0) -> (x1, y1), as :func:`walls_crossed_kernel` counts
    them."""
    length = hypot(x1 - x0, y1 - y0)
    dx = (x1 - x0) / length if length > 0 else 1.0
    dy = (y1 - y0) / length if length > 0 else 0.0
    cx, cy, sx, sy, tdx, tdy, tx, ty = _traversal(ox, oy, res, x0, y0, dx, dy)
    inside = _blocked(occ, cy, cx)
    count = 1 if inside else 0
    while min(tx, ty) <= length:
        if tx < ty:
            cx += sx
            tx += tdx
        else:
            cy += sy
            ty += tdy
        now = _blocked(occ, cy, cx)
        if now and not inside:
            count += 1
        inside = now
    return count
