"""The planner's searches that stop early, against plain reference computations: the nearest
free cell, a search bounded by a distance or by a rival search, the moves of a cell."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarm_fusion.ieee_math import hypot
from swarm_pso_apf.planner import (
    FreeGrid,
    distance_field,
    free_cell_kernel,
    moves_kernel,
    nearest_field,
    search_frontier,
    search_reset,
    search_run,
    search_run_within,
    search_source,
    workspace,
)


def _grid(rng: np.random.Generator, h: int, w: int, blocked: float) -> FreeGrid:
    return FreeGrid(rng.random((h, w)) > blocked, (rng.uniform(-3, 3), rng.uniform(-3, 3)),
                    float(rng.choice([0.25, 0.5, 1.0])))


def test_the_moves_of_a_cell_are_its_free_neighbours_without_cutting_a_corner() -> None:
    # Row 0 at the bottom: the centre (1, 1) has the blocked cell (2, 2) above right.
    free = np.array([[1, 1, 0], [1, 1, 1], [1, 1, 0]], dtype=bool)
    bits = moves_kernel(free)[1 * 3 + 1]
    # MOVES: (-1,-1) (-1,0) (-1,1) (0,-1) (0,1) (1,-1) (1,0) (1,1). (-1,1) is (0,2): blocked.
    # (1,1) is (2,2): blocked. The others are free, and no diagonal passes a blocked corner.
    assert [bool(bits >> k & 1) for k in range(8)] == [True, True, False, True, True, True,
                                                        True, False]
    # From (0, 1): up-right to (1, 2) is free, beside it (1, 1) and (0, 2): (0, 2) is blocked.
    assert not moves_kernel(free)[0 * 3 + 1] >> 7 & 1
    assert moves_kernel(free)[0 * 3 + 2] == 0  # a blocked cell has no moves


def test_the_nearest_free_cell_is_the_first_of_the_nearest_in_row_major_order() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        g = _grid(rng, int(rng.integers(1, 25)), int(rng.integers(1, 25)), rng.uniform(0.3, 1.0))
        h, w = g.free.shape
        x = g.origin[0] + rng.uniform(-2, w * g.resolution + 2)
        y = g.origin[1] + rng.uniform(-2, h * g.resolution + 2)
        row, col = g.cell(np.array([x, y]))
        rr, cc = np.nonzero(g.free)
        want = -1 if len(rr) == 0 else int(
            np.ravel_multi_index((rr, cc), (h, w))[np.argmin((rr - row) ** 2 + (cc - col) ** 2)])
        assert free_cell_kernel(g.free, g.frame, x, y) == want


def test_a_bounded_search_settles_what_lies_within_its_limit_and_goes_on_from_there() -> None:
    rng = np.random.default_rng(6)
    for _ in range(100):
        g = _grid(rng, 30, 40, 0.3)
        full = nearest_field(g, np.array([g.centre(*np.argwhere(g.free)[0])]))
        source = int(np.flatnonzero(g.free)[0])
        ws = workspace(g.free.size)
        search_source(ws, source)
        limit = float(rng.uniform(0.5, 15.0))
        moves, w = moves_kernel(g.free), g.free.shape[1]
        search_run(ws, moves, w, g.frame, limit)
        dist, slot = ws[0], ws[1]
        settled = slot == -2
        flat = full.ravel()
        assert np.array_equal(dist[settled], flat[settled])  # the same bits
        assert np.all(flat[settled] <= limit) and np.all(flat[~settled] > limit)
        assert search_frontier(ws) > limit
        search_run(ws, moves, w, g.frame, math.inf)  # on to the end
        assert np.array_equal(np.where(slot == -2, dist, np.inf), flat)
        search_reset(ws)
        assert np.all(ws[0] == np.inf) and np.all(ws[1] == -1)


def test_a_search_goes_no_farther_than_cells_a_rival_has_nearer() -> None:
    # A corridor of 1 m cells: the robot's search from cell 0, a rival's from cell 9. Cells
    # 0-4 are nearer the robot (4.5 is the midpoint); cell 5 is settled (clearly nearer the
    # rival) but not passed; the cells beyond it are not reached.
    g = FreeGrid(np.ones((1, 10), dtype=bool), (0.0, 0.0), 1.0)
    moves = moves_kernel(g.free)
    mine, rival = workspace(10), workspace(10)
    search_source(rival, 9)
    search_run(rival, moves, 10, g.frame, 20.0)
    search_source(mine, 0)
    search_run_within(mine, moves, 10, g.frame, 20.0, rival, 0.0)
    assert (mine[1] == -2).tolist() == [True] * 6 + [False] * 4
    assert mine[0][:6].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    # With an offset of 2 m (as a robot's distance to its own cell's centre adds to all of
    # its cells) cell 4 is 6 m from it and 5 m from the rival: it stops one cell sooner. At
    # 1 m cell 4 is a tie (5 m both), not clearly the rival's: it is passed.
    for offset, settled in ((2.0, 5), (1.0, 6)):
        again = workspace(10)
        search_source(again, 0)
        search_run_within(again, moves, 10, g.frame, 20.0, rival, offset)
        assert int((again[1] == -2).sum()) == settled


@pytest.mark.parametrize('seed', range(5))
def test_the_distance_field_is_the_plain_dijkstras(seed: int) -> None:
    # A plain Dijkstra over the 8-connected cells (no corner cutting), written out here.
    import heapq

    rng = np.random.default_rng(seed)
    g = _grid(rng, 12, 15, 0.25)
    h, w = g.free.shape
    goal = np.array([g.origin[0] + 7.3 * g.resolution, g.origin[1] + 4.6 * g.resolution])
    field = distance_field(g, goal)
    start = free_cell_kernel(g.free, g.frame, float(goal[0]), float(goal[1]))
    if start < 0:
        assert np.isinf(field).all()
        return
    want = np.full(h * w, np.inf)
    want[start] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, n = heapq.heappop(heap)
        if d > want[n]:
            continue
        r, c = divmod(n, w)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= rr < h and 0 <= cc < w) or \
                        not g.free[rr, cc]:
                    continue
                if dr and dc and not (g.free[rr, c] and g.free[r, cc]):
                    continue
                nd = d + g.resolution * hypot(float(dr), float(dc))
                if nd < want[rr * w + cc]:
                    want[rr * w + cc] = nd
                    heapq.heappush(heap, (nd, rr * w + cc))
    cx, cy = g.centre(*divmod(start, w))
    offset = hypot(cx - goal[0], cy - goal[1])
    want = np.where(np.isfinite(want), want + offset, np.inf).reshape(h, w)
    assert np.array_equal(field, want)
