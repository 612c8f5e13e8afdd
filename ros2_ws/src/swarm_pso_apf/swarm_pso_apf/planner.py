"""Path planning on the known map (section 4.5 models the working space from an image): a
distance field to a goal through the free cells, and the way down it.

The controller reaches an expected position along a planned path instead of by line of sight
and wall following: :func:`distance_field` gives every free cell its shortest-path length to
the goal (Dijkstra over the 8-connected grid of cell centres, no cutting of a wall's corner),
and :func:`waypoint` the point a robot should head for: the farthest cell centre along the
path's steepest descent that it sees in a straight, free line, at most ``lookahead`` away. The
potential field still avoids other robots and whatever the map does not show.

Compiled (numba) kernels on flat arrays (``*_kernel``), which :mod:`swarm_pso_apf.explore` calls
from its own compiled step, and plain wrappers of them on a :class:`FreeGrid`. The search is a
binary-heap Dijkstra: with positive edge lengths every label-setting search ends at the same
floating-point fixpoint, the least over the paths of their lengths summed from the source, so
the order in which cells are settled does not change a single bit of the field. The grid is
given as ``free`` (H, W) bool with row 0 at the lowest y, its lower-left corner ``origin`` (m)
and cell size ``resolution`` (m), as nav_msgs/OccupancyGrid (and
:class:`swarm_sim.world.maps.OccupancyMap`) lay it out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import hypot

__all__ = ['FreeGrid', 'cell_kernel', 'centre_kernel', 'dijkstra_kernel', 'distance_field',
           'field_kernel', 'free_cell_kernel', 'heap_pop', 'heap_sift_up', 'line_free_kernel',
           'moves_kernel', 'nearest_field', 'nearest_kernel', 'search_frontier', 'search_reset',
           'search_run', 'search_run_within', 'search_source', 'start_cell_kernel', 'waypoint',
           'waypoint_kernel', 'workspace']

#: The length of a straight and of a diagonal move, in cells (as ``hypot`` gives them).
STRAIGHT, DIAGONAL = hypot(1.0, 0.0), hypot(1.0, 1.0)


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

    def centre(self, row: int, col: int) -> NDArray[np.float64]:
        """The centre of a cell (m)."""
        return np.array([self.origin[0] + (col + 0.5) * self.resolution,
                         self.origin[1] + (row + 0.5) * self.resolution])

    @property
    def frame(self) -> NDArray[np.float64]:
        """(origin x, origin y, resolution, straight move, diagonal move) as the kernels take
        them (m)."""
        res = self.resolution
        return np.array([self.origin[0], self.origin[1], res, res * STRAIGHT, res * DIAGONAL])


@njit(cache=True)
def cell_kernel(frame: NDArray[np.float64], h: int, w: int, x: float, y: float
                ) -> tuple[int, int]:
    """(row, col) of the point (x, y) (clipped to the grid; a non-finite coordinate: 0)."""
    u = (x - frame[0]) / frame[2]
    v = (y - frame[1]) / frame[2]
    col = min(max(math.floor(u), 0), w - 1) if math.isfinite(u) else 0
    row = min(max(math.floor(v), 0), h - 1) if math.isfinite(v) else 0
    return row, col


@njit(cache=True)
def centre_kernel(frame: NDArray[np.float64], row: int, col: int) -> tuple[float, float]:
    """The centre of a cell (m)."""
    return frame[0] + (col + 0.5) * frame[2], frame[1] + (row + 0.5) * frame[2]


@njit(cache=True)
def free_cell_kernel(free: NDArray[np.bool_], frame: NDArray[np.float64], x: float, y: float
               ) -> int:
    """The flat index of the cell of (x, y), or of the nearest free cell (in cells; the first in
    row-major order among equals) when that one is blocked; -1 when no cell is free. Searched
    ring by ring round the cell, as far as a nearer cell can be."""
    h, w = free.shape
    row, col = cell_kernel(frame, h, w, x, y)
    if free[row, col]:
        return int(row * w + col)
    best, where = -1, -1
    for ring in range(1, max(h, w)):
        if best >= 0 and ring * ring > best:
            break  # every cell of this ring and beyond is farther
        for r in range(max(row - ring, 0), min(row + ring + 1, h)):
            edge = r == row - ring or r == row + ring
            step = 1 if edge else 2 * ring
            for c in range(col - ring, col + ring + 1, step):
                if c < 0 or c >= w or not free[r, c]:
                    continue
                d = (r - row) * (r - row) + (c - col) * (c - col)
                k = r * w + c
                if best < 0 or d < best or (d == best and k < where):
                    best, where = d, k
    return where


@njit(cache=True)
def heap_sift_up(heap_d: NDArray[np.float64], heap_n: NDArray[np.int64],
                 slot: NDArray[np.int64], k: int, d: float, n: int) -> None:
    """Place (d, n) at heap position ``k`` or above, keeping ``slot`` (each cell's position in
    the heap) up to date."""
    while k > 0:
        parent = (k - 1) >> 1
        if heap_d[parent] <= d:
            break
        heap_d[k], heap_n[k] = heap_d[parent], heap_n[parent]
        slot[heap_n[k]] = k
        k = parent
    heap_d[k], heap_n[k] = d, n
    slot[n] = k


@njit(cache=True)
def heap_pop(heap_d: NDArray[np.float64], heap_n: NDArray[np.int64], slot: NDArray[np.int64],
             size: int) -> tuple[float, int, int]:
    """(d, n, new size): the least entry taken off the heap (its cell's slot: -2, done)."""
    d, n = heap_d[0], heap_n[0]
    slot[n] = -2
    size -= 1
    if size == 0:
        return d, n, 0
    last_d, last_n = heap_d[size], heap_n[size]
    k = 0
    while True:
        child = 2 * k + 1
        if child >= size:
            break
        if child + 1 < size and heap_d[child + 1] < heap_d[child]:
            child += 1
        if heap_d[child] >= last_d:
            break
        heap_d[k], heap_n[k] = heap_d[child], heap_n[child]
        slot[heap_n[k]] = k
        k = child
    heap_d[k], heap_n[k] = last_d, last_n
    slot[last_n] = k
    return d, n, size


def workspace(cells: int) -> tuple[NDArray[np.float64], NDArray[np.int64],
                                     NDArray[np.float64], NDArray[np.int64],
                                     NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """The arrays of one bounded search over ``cells`` cells (:func:`search_run`): distances
    (inf), slots (-1: not reached, -2: settled), the heap's distances and cells, the cells
    touched, the cells settled in order, and (heap size, touched, settled; searches and cells
    settled since the workspace was made, for the benchmark)."""
    return (np.full(cells, np.inf), np.full(cells, -1, dtype=np.int64), np.empty(cells),
            np.empty(cells, dtype=np.int64), np.empty(cells, dtype=np.int64),
            np.empty(cells, dtype=np.int64), np.zeros(5, dtype=np.int64))


_SIZE, _TOUCHED, _SETTLED = 0, 1, 2


@njit(cache=True)
def search_reset(ws) -> None:  # type: ignore[no-untyped-def]
    """Make a workspace as new, in the time of the cells its last search touched."""
    dist, slot, _, _, touched, _, count = ws
    for t in range(count[_TOUCHED]):
        dist[touched[t]] = np.inf
        slot[touched[t]] = -1
    count[4] += count[_SETTLED]
    count[3] += count[_TOUCHED] > 0
    count[:3] = 0


@njit(cache=True)
def search_source(ws, cell: int) -> None:  # type: ignore[no-untyped-def]
    """Add a source (distance 0) to a search that has not run yet."""
    dist, slot, heap_d, heap_n, touched, _, count = ws
    if slot[cell] == -1:
        dist[cell] = 0.0
        touched[count[_TOUCHED]] = cell
        count[_TOUCHED] += 1
        heap_sift_up(heap_d, heap_n, slot, count[_SIZE], 0.0, cell)
        count[_SIZE] += 1


@njit(cache=True)
def search_frontier(ws) -> float:  # type: ignore[no-untyped-def]
    """The least distance not settled yet (inf: the search is exhausted)."""
    _dist, _slot, heap_d, _heap_n, _touched, _settled, count = ws
    return heap_d[0] if count[_SIZE] > 0 else np.inf


#: How much nearer (relative to 1 m + the distance) a rival search must have a cell for
#: :func:`search_run_within` to go no farther there: far above the rounding a path's sum of
#: steps gathers (a few ulps a step), far below any real difference.
RIVAL_MARGIN = 1e-9

#: The eight moves of the grid, (row, column) steps; a cell's moves are a bit each.
MOVES = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)],
                 dtype=np.int64)


@njit(cache=True)
def moves_kernel(free: NDArray[np.bool_]) -> NDArray[np.uint8]:
    """(H * W,) the moves each free cell has (bit k: ``MOVES[k]`` leads to a free cell, and a
    diagonal has both cells beside it free); blocked cells have none."""
    h, w = free.shape
    out = np.zeros(h * w, dtype=np.uint8)
    for r in range(h):
        for c in range(w):
            if not free[r, c]:
                continue
            bits = 0
            for k in range(8):
                dr, dc = MOVES[k, 0], MOVES[k, 1]
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
                    continue
                if dr != 0 and dc != 0 and not (free[rr, c] and free[r, cc]):
                    continue
                bits |= 1 << k
            out[r * w + c] = bits
    return out


@njit(cache=True)
def search_run(ws, moves: NDArray[np.uint8], w: int, frame: NDArray[np.float64],  # type: ignore[no-untyped-def]
               limit: float) -> None:
    """Settle every cell of the search whose distance is at most ``limit`` (m) (inf: all it
    reaches), over the grid of width ``w`` whose cells have ``moves`` (:func:`moves_kernel`).
    A settled cell's distance is final; one not settled is farther than ``limit`` (and at least
    :func:`search_frontier`). It can go on later with a larger limit."""
    search_run_within(ws, moves, w, frame, limit, ws, -np.inf)


@njit(cache=True)
def search_run_within(ws, moves: NDArray[np.uint8], w: int, frame: NDArray[np.float64],  # type: ignore[no-untyped-def]
                      limit: float, rival, offset: float) -> None:
    """:func:`search_run` that goes no farther than the cells ``rival`` (another search, run
    as far) has settled clearly nearer to its sources: a cell whose distance + ``offset``
    exceeds the rival's by more than a micrometre is settled, but its moves are not followed
    (every cell beyond it is nearer the rival's sources too). With ``offset`` -inf, none is."""
    rival_dist, rival_slot, _heap_d, _heap_n, _touched, _settled, _count = rival
    dist, slot, heap_d, heap_n, touched, settled, count = ws
    straight, diagonal = frame[3], frame[4]
    step = np.empty(8, dtype=np.int64)
    length = np.empty(8)
    for k in range(8):
        step[k] = MOVES[k, 0] * w + MOVES[k, 1]
        length[k] = diagonal if MOVES[k, 0] != 0 and MOVES[k, 1] != 0 else straight
    size, n_touched, n_settled = count[_SIZE], count[_TOUCHED], count[_SETTLED]
    while size > 0 and heap_d[0] <= limit:
        d, n, size = heap_pop(heap_d, heap_n, slot, size)
        settled[n_settled] = n
        n_settled += 1
        if rival_slot[n] == -2:
            own = d + offset
            if rival_dist[n] < own - RIVAL_MARGIN * (1.0 + own):
                continue
        bits = moves[n]
        for k in range(8):
            if not (bits >> k) & 1:
                continue
            m = n + step[k]
            if slot[m] == -2:
                continue
            nd = d + length[k]
            if nd < dist[m]:
                dist[m] = nd
                if slot[m] == -1:
                    touched[n_touched] = m
                    n_touched += 1
                    heap_sift_up(heap_d, heap_n, slot, size, nd, m)
                    size += 1
                else:
                    heap_sift_up(heap_d, heap_n, slot, slot[m], nd, m)
    count[_SIZE], count[_TOUCHED], count[_SETTLED] = size, n_touched, n_settled


@njit(cache=True)
def dijkstra_kernel(free: NDArray[np.bool_], frame: NDArray[np.float64],
                    sources: NDArray[np.int64], out: NDArray[np.float64]) -> None:
    """The shortest-path length (m) from the nearest of the cells ``sources`` (flat indices,
    each at 0) to every free cell, written into ``out`` (H * W; inf: not reached or blocked),
    over the 8-connected free cells, a diagonal only where both cells beside it are free."""
    n = free.size
    ws = (out, np.full(n, -1, dtype=np.int64), np.empty(n), np.empty(n, dtype=np.int64),
          np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64), np.zeros(5, dtype=np.int64))
    out[:] = np.inf
    for s in sources:
        search_source(ws, s)
    search_run(ws, moves_kernel(free), free.shape[1], frame, np.inf)


@njit(cache=True)
def field_kernel(free: NDArray[np.bool_], frame: NDArray[np.float64], x: float, y: float,
                 out: NDArray[np.float64]) -> None:
    """:func:`distance_field` to the goal (x, y) written into ``out`` (H * W)."""
    h, w = free.shape
    cell = free_cell_kernel(free, frame, x, y)
    if cell < 0:
        out[:] = np.inf
        return
    dijkstra_kernel(free, frame, np.array([cell], dtype=np.int64), out)
    cx, cy = centre_kernel(frame, cell // w, cell % w)
    # The goal's own cell: the straight step from its centre to the goal itself.
    offset = hypot(cx - x, cy - y)
    for k in range(h * w):
        if math.isfinite(out[k]):
            out[k] = out[k] + offset


@njit(cache=True)
def nearest_kernel(free: NDArray[np.bool_], frame: NDArray[np.float64],
                   points: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """:func:`nearest_field` of ``points`` (P, 2) written into ``out`` (H * W)."""
    cells = np.empty(len(points), dtype=np.int64)
    n = 0
    for k in range(len(points)):
        cell = free_cell_kernel(free, frame, points[k, 0], points[k, 1])
        if cell >= 0:
            cells[n] = cell
            n += 1
    if n == 0:
        out[:] = np.inf
        return
    dijkstra_kernel(free, frame, cells[:n], out)


def distance_field(grid: FreeGrid, goal: NDArray[np.float64]) -> NDArray[np.float64]:
    """(H, W) shortest-path length from every free cell centre to ``goal`` (m), inf where the
    goal cannot be reached (and in blocked cells). A goal in a blocked cell is moved to the
    nearest free cell centre."""
    out = np.empty(grid.free.size)
    field_kernel(np.ascontiguousarray(grid.free), grid.frame, float(goal[0]), float(goal[1]),
                 out)
    return out.reshape(grid.free.shape)


def nearest_field(grid: FreeGrid, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(H, W) shortest-path length from every free cell centre to the nearest of the cells of
    ``points`` (P, 2) (m; each point's cell as for :func:`distance_field`, from its centre):
    one search from all of them at once."""
    out = np.empty(grid.free.size)
    nearest_kernel(np.ascontiguousarray(grid.free), grid.frame,
                   np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2)),
                   out)
    return out.reshape(grid.free.shape)


@njit(cache=True)
def line_free_kernel(free: NDArray[np.bool_], frame: NDArray[np.float64], ax: float,
                     ay: float, bx: float, by: float) -> bool:
    """True when the segment a-b crosses free cells only (sampled every quarter cell); the
    cell ``a`` lies in does not count (a robot may stand closer to a wall than the grid's
    free cells reach)."""
    h, w = free.shape
    start_r, start_c = cell_kernel(frame, h, w, ax, ay)
    dx, dy = bx - ax, by - ay
    n = max(2, math.ceil(hypot(dx, dy) / (0.25 * frame[2])) + 1)
    step = 1.0 / (n - 1)  # the samples as numpy.linspace(0, 1, n) places them
    for i in range(n):
        t = 1.0 if i == n - 1 else i * step
        r, c = cell_kernel(frame, h, w, ax + t * dx, ay + t * dy)
        if not free[r, c] and not (r == start_r and c == start_c):
            return False
    return True


@njit(cache=True)
def start_cell_kernel(frame: NDArray[np.float64], field: NDArray[np.float64], x: float, y: float
                ) -> tuple[int, int]:
    """The robot's cell, or where it stands off the grid's free cells (against a wall), the
    nearest cell within two that has a way to the goal; (-1, -1): none."""
    h, w = field.shape
    r, c = cell_kernel(frame, h, w, x, y)
    if math.isfinite(field[r, c]):
        return r, c
    best, where_r, where_c = math.inf, -1, -1
    for rr in range(max(r - 2, 0), min(r + 3, h)):
        for cc in range(max(c - 2, 0), min(c + 3, w)):
            if math.isfinite(field[rr, cc]):
                px, py = centre_kernel(frame, rr, cc)
                d = hypot(px - x, py - y)
                if d < best:
                    best, where_r, where_c = d, rr, cc
    return where_r, where_c


@njit(cache=True)
def waypoint_kernel(free: NDArray[np.bool_], frame: NDArray[np.float64],
                    field: NDArray[np.float64], x: float, y: float, gx: float, gy: float,
                    lookahead: float) -> tuple[float, float]:
    """:func:`waypoint` of a robot at (x, y) to the goal (gx, gy); ``field`` (H, W)."""
    if hypot(gx - x, gy - y) <= lookahead and line_free_kernel(free, frame, x, y, gx, gy):
        return gx, gy
    r, c = start_cell_kernel(frame, field, x, y)
    if r < 0:
        return gx, gy
    h, w = field.shape
    own_r, own_c = cell_kernel(frame, h, w, x, y)
    out_x, out_y = centre_kernel(frame, r, c)
    moved = r != own_r or c != own_c
    for _ in range(int(2 * lookahead / frame[2]) + 2):
        # The lowest neighbour the grid's own moves reach (no cutting of a wall's corner).
        nr, nc = r, c
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
                    continue
                if dr != 0 and dc != 0 and not (free[r + dr, c] and free[r, c + dc]):
                    continue
                if field[rr, cc] < field[nr, nc]:
                    nr, nc = rr, cc
        if nr == r and nc == c:
            break  # the goal's cell: nowhere lower
        px, py = centre_kernel(frame, nr, nc)
        if moved and (hypot(px - x, py - y) > lookahead
                      or not line_free_kernel(free, frame, x, y, px, py)):
            break
        out_x, out_y, r, c, moved = px, py, nr, nc, True
    return out_x, out_y


def waypoint(grid: FreeGrid, field: NDArray[np.float64], position: NDArray[np.float64],
             goal: NDArray[np.float64], lookahead: float) -> NDArray[np.float64]:
    """Where a robot at ``position`` should head for along the field's path to ``goal``.

    Walks the steepest descent of ``field`` from the robot's cell, cell by cell along the
    grid's own moves, and returns the last cell centre of the walk that is within
    ``lookahead`` and in a straight free line from the robot (at least the first one), or the
    goal itself when that is near and in sight. Where no cell near the robot has a way to the
    goal, the goal itself.
    """
    return np.array(waypoint_kernel(np.ascontiguousarray(grid.free), grid.frame,
                                    np.ascontiguousarray(field, dtype=np.float64),
                                    float(position[0]), float(position[1]), float(goal[0]),
                                    float(goal[1]), float(lookahead)))
