"""T*, a run's physical limit: the fewest steps in which any of its robots could reach the miner.

For each robot, the shortest path through the cells a robot of its radius can drive through
(:func:`swarm_pso_apf.explore.planning_grid`: the free cells, at most 0.5 m a side, whose centre
is more than the radius from a wall) from its start to within the capture radius of the miner,
divided by the distance it covers in a step at full speed (``v_max * dt``). T* is the least of
these over the run's robots. A search can do no better: it would have to know where the miner is
and drive straight there without turning, so ``steps / T*`` (a run's *efficiency*) is at least
about 1, and it is the measure published gas-source-localisation results use (the path a robot
drove over the shortest path).

The paths are 16-connected: the eight neighbours and the eight knight's moves ((1, 2) and its
turns), each allowed only where the cells it passes through are free (a diagonal: both cells
beside it; a knight's move: the two cells its segment crosses). Their length is at most 2.7 %
(1 / cos(atan(1/2) / 2)) over the straight line in open space, and never shorter than a path a
robot of that radius can drive.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays
from swarm_fusion.ieee_math import hypot
from swarm_pso_apf.explore import planning_grid
from swarm_pso_apf.map_cache import map_cached
from swarm_pso_apf.planner import FreeGrid, free_cell_kernel, heap_pop, heap_sift_up

__all__ = ['MOVES16', 'geodesic_kernel', 'oracle_distances', 'oracle_field', 'oracle_steps']

#: The 16 moves, (row, column) steps: the 8 neighbours, then the 8 knight's moves.
MOVES16 = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1),
                    (-2, -1), (-2, 1), (-1, -2), (-1, 2), (1, -2), (1, 2), (2, -1), (2, 1)],
                   dtype=np.int64)


@njit(cache=True)
def _move_free(free: NDArray[np.bool_], r: int, c: int, dr: int, dc: int) -> bool:
    """The move (dr, dc) from the free cell (r, c) ends in a free cell on the grid and passes
    only through free cells."""
    h, w = free.shape
    rr, cc = r + dr, c + dc
    if not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
        return False
    if abs(dr) == 1 and abs(dc) == 1:
        return bool(free[rr, c] and free[r, cc])
    if abs(dr) == 2:  # crosses (r + dr/2, c) and (r + dr/2, c + dc)
        return bool(free[r + dr // 2, c] and free[r + dr // 2, cc])
    if abs(dc) == 2:  # crosses (r, c + dc/2) and (r + dr, c + dc/2)
        return bool(free[r, c + dc // 2] and free[rr, c + dc // 2])
    return True


@njit(cache=True)
def geodesic_kernel(free: NDArray[np.bool_], resolution: float, sources: NDArray[np.int64],
                    start: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """The shortest 16-connected path length (m) to every free cell from the cells ``sources``
    (distinct flat indices, each starting at its ``start`` distance), written into ``out``
    (H * W; inf: not reached or blocked). Dijkstra with a binary heap."""
    h, w = free.shape
    n = h * w
    slot = np.full(n, -1, dtype=np.int64)
    heap_d = np.empty(n)
    heap_n = np.empty(n, dtype=np.int64)
    out[:] = np.inf
    size = 0
    for i in range(len(sources)):  # distinct cells
        out[sources[i]] = start[i]
        heap_sift_up(heap_d, heap_n, slot, size, start[i], sources[i])
        size += 1
    length = np.empty(16)
    for k in range(16):
        length[k] = resolution * hypot(MOVES16[k, 0], MOVES16[k, 1])
    while size > 0:
        d, m, size = heap_pop(heap_d, heap_n, slot, size)
        r, c = m // w, m % w
        for k in range(16):
            dr, dc = MOVES16[k, 0], MOVES16[k, 1]
            if not _move_free(free, r, c, dr, dc):
                continue
            q = (r + dr) * w + c + dc
            if slot[q] == -2:
                continue
            nd = d + length[k]
            if nd < out[q]:
                out[q] = nd
                if slot[q] == -1:
                    heap_sift_up(heap_d, heap_n, slot, size, nd, q)
                    size += 1
                else:
                    heap_sift_up(heap_d, heap_n, slot, slot[q], nd, q)


def oracle_field(free: NDArray[np.bool_], origin: tuple[float, float], resolution: float,
                 radius: float, target: tuple[float, float], capture: float
                 ) -> tuple[FreeGrid, NDArray[np.float64]]:
    """The planning grid of a robot of ``radius`` and every cell's shortest path (m) to within
    ``capture`` of ``target`` ((H, W); inf where it cannot get). The cells whose centre is
    within the capture radius start at 0; those a little beyond it, and the nearest free cell
    when none is that near, at their distance beyond it (so that a miner against a wall, whose
    capture disc the robot's radius keeps it out of, is still reached as near as it can be)."""
    def make() -> tuple[FreeGrid, NDArray[np.float64]]:
        grid = planning_grid(free, origin, resolution, radius)
        h, w = grid.free.shape
        res = grid.resolution
        xs = grid.origin[0] + (np.arange(w) + 0.5) * res
        ys = grid.origin[1] + (np.arange(h) + 0.5) * res
        gap = ieee_arrays.hypot(xs[None, :] - target[0], ys[:, None] - target[1]) - capture
        near = grid.free & (gap <= res)
        if not near.any():
            nearest = free_cell_kernel(grid.free, grid.frame, target[0], target[1])
            if nearest >= 0:
                near.flat[nearest] = True
        sources = np.flatnonzero(near).astype(np.int64)
        out = np.empty(h * w)
        geodesic_kernel(grid.free, res, sources, np.maximum(gap.ravel()[sources], 0.0), out)
        return grid, out.reshape(h, w)

    params = (tuple(origin), float(resolution), float(radius), tuple(target), float(capture))
    return map_cached('oracle', free, params, make)


def oracle_distances(free: NDArray[np.bool_], origin: tuple[float, float], resolution: float,
                     radii: NDArray[np.float64], starts: NDArray[np.float64],
                     target: tuple[float, float], capture: float) -> NDArray[np.float64]:
    """(N,) each robot's shortest path (m) from its start (N, 2+) to within ``capture`` of
    ``target``, a robot of ``radii[i]`` on the free cells ``free`` (inf: it cannot get there).
    A start whose cell is closer to a wall than the radius is taken at the nearest cell that
    is not."""
    out = np.empty(len(starts))
    for radius in np.unique(radii):  # one field per size of robot
        grid, field = oracle_field(free, origin, resolution, float(radius), target, capture)
        for i in np.flatnonzero(radii == radius):
            cell = free_cell_kernel(grid.free, grid.frame, float(starts[i, 0]),
                                    float(starts[i, 1]))
            out[i] = field.flat[cell] if cell >= 0 else np.inf
    return out


def oracle_steps(distances: NDArray[np.float64], v_max: NDArray[np.float64], dt: float) -> float:
    """T*: the fewest steps of ``dt`` in which one of the robots (``distances`` (N,) to the
    miner, top speeds ``v_max`` (N,)) could reach the miner, to 0.1 step; -1 when none can."""
    steps = np.asarray(distances) / (np.asarray(v_max) * dt)
    best = float(steps.min()) if len(steps) else math.inf
    return round(best, 1) if math.isfinite(best) else -1.0
