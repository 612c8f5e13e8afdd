"""Path planning on the known map (section 4.5 models the working space from an image): a
distance field to a goal through the free cells, and the way down it.

The controller reaches an expected position along a planned path instead of by line of sight
and wall following: :func:`distance_field` gives every free cell its shortest-path length to
the goal (Dijkstra over the 8-connected grid of cell centres, no cutting of a wall's corner),
and :func:`waypoint` the point a robot should head for: the farthest cell centre along the
path's steepest descent that it sees in a straight, free line, at most ``lookahead`` away. The
potential field still avoids other robots and whatever the map does not show.

Pure numpy and scipy. The grid is given as ``free`` (H, W) bool with row 0 at the lowest y,
its lower-left corner ``origin`` (m) and cell size ``resolution`` (m), as nav_msgs/OccupancyGrid
(and :class:`swarm_sim.world.maps.OccupancyMap`) lay it out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import sparse
from scipy.sparse import csgraph

__all__ = ['FreeGrid', 'distance_field', 'nearest_field', 'waypoint']

# 8-connected moves, one of each opposite pair, and the cells a diagonal must not cut.
_MOVES = ((0, 1, ()), (1, 0, ()), (1, 1, ((1, 0), (0, 1))), (1, -1, ((1, 0), (0, -1))))


@dataclass(frozen=True)
class FreeGrid:
    """Where a robot may drive: free cells, optionally shrunk by the robot's radius."""

    free: NDArray[np.bool_]  # (H, W)
    origin: tuple[float, float]  # (m)
    resolution: float  # (m)

    def cell(self, xy: NDArray[np.float64]) -> tuple[int, int]:
        """(row, col) of a point (clipped to the grid)."""
        h, w = self.free.shape
        col = min(max(math.floor((float(xy[0]) - self.origin[0]) / self.resolution), 0), w - 1)
        row = min(max(math.floor((float(xy[1]) - self.origin[1]) / self.resolution), 0), h - 1)
        return row, col

    def graph(self) -> sparse.csr_matrix:
        """The 8-connected graph of the free cells (built once per grid)."""
        built = self.__dict__.get('_graph')
        if built is None:
            built = _graph(self.free, self.resolution)
            object.__setattr__(self, '_graph', built)
        return built

    def centre(self, row: int, col: int) -> NDArray[np.float64]:
        """The centre of a cell (m)."""
        return np.array([self.origin[0] + (col + 0.5) * self.resolution,
                         self.origin[1] + (row + 0.5) * self.resolution])


def _graph(free: NDArray[np.bool_], res: float) -> sparse.csr_matrix:
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, lengths = [], [], []
    for dr, dc, via in _MOVES:
        r0, r1 = 0, h - dr
        c0, c1 = max(0, -dc), w - max(0, dc)
        ok = free[r0:r1, c0:c1] & free[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        for vr, vc in via:
            ok &= free[r0 + vr:r1 + vr, c0 + vc:c1 + vc]
        a, b = idx[r0:r1, c0:c1][ok], idx[r0 + dr:r1 + dr, c0 + dc:c1 + dc][ok]
        step = res * math.hypot(dr, dc)
        rows += [a, b]
        cols += [b, a]
        lengths += [np.full(len(a), step)] * 2
    return sparse.csr_matrix((np.concatenate(lengths), (np.concatenate(rows),
                                                        np.concatenate(cols))),
                             shape=(h * w, h * w))


def _free_cell(grid: FreeGrid, point: NDArray[np.float64]) -> tuple[int, int] | None:
    """The cell of ``point``, or the nearest free cell when that one is blocked; None when no
    cell is free."""
    free = grid.free
    row, col = grid.cell(point)
    if not free[row, col]:
        rr, cc = np.nonzero(free)
        if len(rr) == 0:
            return None
        k = int(np.argmin((rr - row) ** 2 + (cc - col) ** 2))
        row, col = int(rr[k]), int(cc[k])
    return row, col


def distance_field(grid: FreeGrid, goal: NDArray[np.float64]) -> NDArray[np.float64]:
    """(H, W) shortest-path length from every free cell centre to ``goal`` (m), inf where the
    goal cannot be reached (and in blocked cells). A goal in a blocked cell is moved to the
    nearest free cell centre."""
    free = grid.free
    h, w = free.shape
    cell = _free_cell(grid, goal)
    if cell is None:
        return np.full((h, w), np.inf)
    row, col = cell
    dist = csgraph.dijkstra(grid.graph(), directed=False, indices=row * w + col)
    out = np.asarray(dist).reshape(h, w)
    # The goal's own cell: the straight step from its centre to the goal itself.
    out = out + float(np.hypot(*(grid.centre(row, col) - goal))) * np.isfinite(out)
    return np.where(free, out, np.inf)


def nearest_field(grid: FreeGrid, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(H, W) shortest-path length from every free cell centre to the nearest of the cells of
    ``points`` (P, 2) (m; each point's cell as for :func:`distance_field`, from its centre):
    one search from all of them at once."""
    free = grid.free
    h, w = free.shape
    cells = [c for c in (_free_cell(grid, p) for p in np.asarray(points).reshape(-1, 2))
             if c is not None]
    if not cells:
        return np.full((h, w), np.inf)
    dist = csgraph.dijkstra(grid.graph(), directed=False,
                            indices=[r * w + c for r, c in cells], min_only=True)
    return np.where(free, np.asarray(dist).reshape(h, w), np.inf)


def _line_free(grid: FreeGrid, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """True when the segment a-b crosses free cells only (sampled every quarter cell); the
    cell ``a`` lies in does not count (a robot may stand closer to a wall than the grid's
    free cells reach)."""
    start = grid.cell(a)
    n = max(2, math.ceil(float(np.hypot(*(b - a))) / (0.25 * grid.resolution)) + 1)
    pts = a[None, :] + np.linspace(0.0, 1.0, n)[:, None] * (b - a)[None, :]
    h, w = grid.free.shape
    cols = np.clip(np.floor((pts[:, 0] - grid.origin[0]) / grid.resolution), 0, w - 1)
    rows = np.clip(np.floor((pts[:, 1] - grid.origin[1]) / grid.resolution), 0, h - 1)
    rows_i, cols_i = rows.astype(np.int64), cols.astype(np.int64)
    own = (rows_i == start[0]) & (cols_i == start[1])
    return bool(np.all(own | grid.free[rows_i, cols_i]))


def _start_cell(grid: FreeGrid, field: NDArray[np.float64], position: NDArray[np.float64]
                ) -> tuple[int, int] | None:
    """The robot's cell, or where it stands off the grid's free cells (against a wall), the
    nearest cell within two that has a way to the goal."""
    h, w = field.shape
    r, c = grid.cell(position)
    if np.isfinite(field[r, c]):
        return r, c
    best, where = math.inf, None
    for rr in range(max(r - 2, 0), min(r + 3, h)):
        for cc in range(max(c - 2, 0), min(c + 3, w)):
            if np.isfinite(field[rr, cc]):
                d = float(np.hypot(*(grid.centre(rr, cc) - position)))
                if d < best:
                    best, where = d, (rr, cc)
    return where


def waypoint(grid: FreeGrid, field: NDArray[np.float64], position: NDArray[np.float64],
             goal: NDArray[np.float64], lookahead: float) -> NDArray[np.float64]:
    """Where a robot at ``position`` should head for along the field's path to ``goal``.

    Walks the steepest descent of ``field`` from the robot's cell, cell by cell along the
    grid's own moves, and returns the last cell centre of the walk that is within
    ``lookahead`` and in a straight free line from the robot (at least the first one), or the
    goal itself when that is near and in sight. Where no cell near the robot has a way to the
    goal, the goal itself.
    """
    goal = np.asarray(goal, dtype=np.float64)
    if np.hypot(*(goal - position)) <= lookahead and _line_free(grid, position, goal):
        return goal
    start = _start_cell(grid, field, position)
    if start is None:
        return goal
    h, w = field.shape
    r, c = start
    out = grid.centre(r, c)
    moved = start != grid.cell(position)
    free = grid.free
    for _ in range(int(2 * lookahead / grid.resolution) + 2):
        # The lowest neighbour the grid's own moves reach (no cutting of a wall's corner).
        nr, nc = r, c
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
                    continue
                if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                    continue
                if field[rr, cc] < field[nr, nc]:
                    nr, nc = rr, cc
        if (nr, nc) == (r, c):
            break  # the goal's cell: nowhere lower
        p = grid.centre(nr, nc)
        if moved and (np.hypot(*(p - position)) > lookahead
                      or not _line_free(grid, position, p)):
            break
        out, r, c, moved = p, nr, nc, True
    return out
