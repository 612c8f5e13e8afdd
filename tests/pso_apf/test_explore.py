"""Coordinated coverage (robust-fusion): the bookkeeping and the choice of goals, by hand."""

from __future__ import annotations

import numpy as np
import pytest
from swarm_pso_apf.explore import Coverage, explore_step, initial_explore, planning_grid
from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import FreeGrid

# A corridor 20 m long and 1 m wide, 1 m cells: coverage cells at x = 0.5 ... 19.5.
FREE = np.ones((1, 20), dtype=bool)
GRID = FreeGrid(FREE, (0.0, 0.0), 1.0)
P = MotionParams(explore_cell=1.0, cover_radius=1.5, goal_distance=3.0, lookahead=2.0)


def test_coverage_cells_are_the_free_ones_and_a_robot_covers_its_radius() -> None:
    walled = FreeGrid(np.array([[True, False, True]]), (0.0, 0.0), 1.0)
    c = Coverage.of(walled, 1.0)
    assert c.centres.tolist() == [[0.5, 0.5], [2.5, 0.5]]  # not the wall's cell
    cov = Coverage.of(GRID, 1.0)
    near = cov.near(np.array([[4.0, 0.5]]), 1.5)
    # Centres within 1.5 m of x = 4: 2.5 ... 5.5 (|x - 4| <= 1.5).
    assert cov.centres[near][:, 0].tolist() == [2.5, 3.5, 4.5, 5.5]


def test_a_robot_explores_its_own_side_and_counts_what_others_covered() -> None:
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 2)
    grids = [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)]
    # Robot 0 at x = 8 hears robot 1 at x = 12: the cells nearer robot 1 are its to cover.
    out, state = explore_step(state, grids, cov, np.array([[8.0, 0.5]]), np.array([0]),
                              np.array([0]), np.array([1]), np.array([[12.0, 0.5]]),
                              np.array([[0.0, 0.0]]), np.array([False]), P)
    covered = cov.centres[state.covered[0]][:, 0].tolist()
    assert covered == [6.5, 7.5, 8.5, 9.5, 10.5, 11.5, 12.5, 13.5]  # its own and robot 1's
    # Its goal: the nearest uncovered cell on its own side at least 3 m away along the
    # corridor: x = 5.5 (2.5 m away) is too near, 4.5 is the one.
    assert state.goal[0].tolist() == [4.5, 0.5]
    assert state.goals_chosen.tolist() == [1]
    # The way is planned on 0.5 m cells (planning_grid splits coarser maps): the last cell
    # centre down the way within the 2 m lookahead, on the row the robot stands in.
    assert out[0].tolist() == [6.25, 0.75]


def test_evidence_draws_the_goal_to_its_side() -> None:
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 1)
    grids = [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)]
    # Alone at x = 10, with evidence at x = 18: the uncovered cell minimising
    # corridor distance + 2 x distance to the evidence is at the far end towards it.
    _, state = explore_step(state, grids, cov, np.array([[10.0, 0.5]]), np.array([0]),
                            np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.int64),
                            np.zeros((0, 2)), np.array([[18.0, 0.5]]), np.array([True]), P)
    # x = 17.5: 7.5 + 2 x 0.5 = 8.5; x = 18.5: 8.5 + 1 = 9.5; x = 16.5: 6.5 + 3 = 9.5.
    assert state.goal[0].tolist() == [17.5, 0.5]


def test_bounds_are_counted_per_cell_with_their_slack() -> None:
    from swarm_pso_apf.explore import rule_out

    cov = Coverage.of(FreeGrid(np.ones((1, 4), dtype=bool), (0.0, 0.0), 1.0), 1.0)
    counts = np.zeros(4, dtype=np.int64)
    # Bound 1 m at x = 0.5, slack 0.5: centres 0.5, 1.5 (<= 1.5 m away) stay, 2.5, 3.5 out.
    counts = rule_out(counts, cov, np.array([[0.5, 0.5]]), np.array([1.0]), 0.5)
    assert counts.tolist() == [0, 0, 1, 1]
    # Bound 0.5 m at x = 3.5: 0.5 and 1.5 are more than 1 m away. No bound (inf) counts nothing.
    counts = rule_out(counts, cov, np.array([[3.5, 0.5], [0.5, 0.5]]), np.array([0.5, np.inf]),
                      0.5)
    assert counts.tolist() == [1, 1, 1, 1]


def test_a_range_bound_sends_the_goal_where_the_miner_can_be_and_beats_the_evidence() -> None:
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 2)
    grids = [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)]
    # Alone at x = 10 with evidence at x = 18; robot 1, heard at x = 3, heard the miner
    # within 1 m (slack 1.5): only cells 0.5 ... 5.5 are consistent with it (|x - 3| <= 2.5).
    # The evidence would pull to the far end; the bound wins. Robot 1 at x = 3 covered 1.5 ...
    # 4.5, so 0.5 and 5.5 are left, both nearer robot 1 than robot 0 (no cell of its own
    # there: all count), and the cost picks 5.5: 4.5 + 2 x 12.5 = 29.5 against 9.5 + 2 x 17.5.
    p = MotionParams(explore_cell=1.0, cover_radius=1.5, goal_distance=3.0, lookahead=2.0,
                     bound_slack=1.5)
    _, state = explore_step(state, grids, cov, np.array([[10.0, 0.5]]), np.array([0]),
                            np.array([0]), np.array([1]), np.array([[3.0, 0.5]]),
                            np.array([[18.0, 0.5]]), np.array([True]), p,
                            np.array([[10.0, 0.5]]), np.array([np.inf]), np.array([1.0]))
    assert state.ruled_out[0].tolist() == [0] * 6 + [1] * 14
    assert state.goal[0].tolist() == [5.5, 0.5]
    # Without bounds the evidence decides (as in test_evidence_draws_the_goal_to_its_side).
    off = MotionParams(explore_cell=1.0, cover_radius=1.5, goal_distance=3.0, lookahead=2.0,
                       use_bounds=False)
    _, free = explore_step(initial_explore(cov, 1, 2), grids, cov, np.array([[10.0, 0.5]]),
                           np.array([0]), np.array([0]), np.array([1]), np.array([[3.0, 0.5]]),
                           np.array([[18.0, 0.5]]), np.array([True]), off,
                           np.array([[10.0, 0.5]]), np.array([np.inf]), np.array([1.0]))
    assert free.goal[0].tolist() == [17.5, 0.5]


def test_far_from_a_bound_a_robot_climbs_the_gas_slope_and_covers_once_confined() -> None:
    from swarm_pso_apf.explore import Climb

    # An open 20 m x 20 m room of 1 m cells; robot 0 at (10, 10) with evidence. Its readings
    # (own, and heard from robot 1 at the points below) rise along +x: log c = 0.2 x. 400 m^2
    # uncovered: more than a climb_area of 100 m^2, so its first goal is 4 m up the slope,
    # (14, 10).
    free = np.ones((20, 20), dtype=bool)
    grids = [planning_grid(free, (0.0, 0.0), 1.0, 0.0)]
    cov = Coverage.of(FreeGrid(free, (0.0, 0.0), 1.0), 1.0)
    p = MotionParams(explore_cell=1.0, cover_radius=1.5, climb_area=100.0, climb_step=4.0)
    x, nb = np.array([10.0, 10.0]), np.array([15.0, 12.0])
    pts = np.array([[8.0, 9.0], [9.0, 11.0], [11.0, 9.5], [12.0, 10.5], [10.0, 8.0],
                    [10.5, 12.0], [9.5, 10.0], [11.5, 11.0]])
    state = initial_explore(cov, 1, 2)

    def step(state, at, bound, k):  # type: ignore[no-untyped-def]
        return explore_step(state, grids, cov, x[None, :], np.array([0]),
                            np.zeros(len(pts), dtype=np.intp), np.ones(len(pts), dtype=np.int64),
                            pts, nb[None, :], np.array([True]), p, at[None, :],
                            np.array([bound]), np.full(len(pts), np.inf),
                            Climb(k, np.array([np.exp(0.2 * x[0])]), np.exp(0.2 * pts[:, 0])))

    _, state = step(state, x, np.inf, 0)
    assert state.climbing.tolist() == [True]
    assert state.goal[0] == pytest.approx([14.0, 10.0], abs=1e-9)
    # A bound of 2 m at (15, 12) leaves about pi (2 + 1.5)^2 = 38 m^2: it covers those instead.
    _, state = step(state, nb, 2.0, 2)
    assert state.climbing.tolist() == [False]
    assert np.hypot(*(state.goal[0] - nb)) <= 3.5


def test_the_gas_slope_is_the_plane_through_log_concentration() -> None:
    from swarm_pso_apf.explore import gas_slope

    rng = np.random.default_rng(3)
    pts = rng.uniform(-2.0, 2.0, size=(12, 2))
    # log c = 1 + 0.3 x - 0.4 y rises along (0.3, -0.4) / 0.5 = (0.6, -0.8).
    up = gas_slope(pts, 1.0 + 0.3 * pts[:, 0] - 0.4 * pts[:, 1])
    assert up is not None and up.tolist() == pytest.approx([0.6, -0.8], abs=1e-9)
    # Fewer than 8 readings, all at one spot, or noise with no slope: no direction.
    assert gas_slope(pts[:7], pts[:7, 0]) is None
    assert gas_slope(np.zeros((10, 2)), np.arange(10.0)) is None
    assert gas_slope(pts, 0.05 * rng.standard_normal(12)) is None


def test_where_the_slope_points_into_rock_a_robot_remembers_it_and_climbs_no_more_there() -> None:
    from dataclasses import replace

    from swarm_pso_apf.explore import Climb

    # A room of 13 m x 20 m (x < 13 free, rock beyond), gas rising along +x: log c = 0.2 x
    # (the plume comes through the rock). From (10, 10) the 4 m step up is (14, 10), in the
    # rock: no climb, the place is a sink, the robot covers. From (11, 10), 1 m away (sink
    # radius 5 m), it does not try again (no second sink); from (3, 10), 7 m away, (7, 10) is
    # free and 4 m along the room: it climbs.
    free = np.zeros((20, 20), dtype=bool)
    free[:, :13] = True
    grids = [planning_grid(free, (0.0, 0.0), 1.0, 0.0)]
    cov = Coverage.of(FreeGrid(free, (0.0, 0.0), 1.0), 1.0)
    p = MotionParams(explore_cell=1.0, cover_radius=1.5, climb_area=50.0, climb_step=4.0,
                     sink_radius=5.0, use_bounds=False)
    offsets = np.array([[-2.0, -1.0], [-1.0, 1.0], [1.0, -0.5], [2.0, 0.5], [0.0, -2.0],
                        [0.5, 2.0], [-0.5, 0.0], [1.5, 1.0]])

    def renew_at(state, x):  # type: ignore[no-untyped-def]
        # A goal to choose (a fresh start), with the sinks remembered so far.
        fresh = replace(initial_explore(cov, 1, 2), sinks=state.sinks,
                        sink_next=state.sink_next)
        pts = x + offsets
        return explore_step(fresh, grids, cov, x[None, :], np.array([0]),
                            np.zeros(len(pts), dtype=np.intp), np.ones(len(pts), dtype=np.int64),
                            pts, x[None, :], np.array([True]), p, x[None, :],
                            np.array([np.inf]), np.full(len(pts), np.inf),
                            Climb(0, np.array([np.exp(0.2 * x[0])]), np.exp(0.2 * pts[:, 0])))[1]

    state = renew_at(initial_explore(cov, 1, 2), np.array([10.0, 10.0]))
    assert state.climbing.tolist() == [False]
    assert state.sink_next.tolist() == [1]
    assert state.sinks[0, 0].tolist() == [10.0, 10.0]
    state = renew_at(state, np.array([11.0, 10.0]))
    assert state.climbing.tolist() == [False]
    assert state.sink_next.tolist() == [1]
    state = renew_at(state, np.array([3.0, 10.0]))
    assert state.climbing.tolist() == [True]
    assert state.goal[0] == pytest.approx([7.0, 10.0], abs=1e-9)
    # Without the memory (radius 0) it tries the rock again from (11, 10) and finds a second sink.
    p = replace(p, sink_radius=0.0)
    again = renew_at(renew_at(initial_explore(cov, 1, 2), np.array([10.0, 10.0])),
                     np.array([11.0, 10.0]))
    assert again.sink_next.tolist() == [2]


def _plain_goal(grid: FreeGrid, cov: Coverage, left: np.ndarray, position: np.ndarray,
                mates: np.ndarray, evidence: np.ndarray | None, p: MotionParams) -> np.ndarray:
    """The goal rule written out with whole fields (the module docstring's rule, as numpy)."""
    from swarm_pso_apf.planner import distance_field, nearest_field

    if not left.any():
        return position
    road = distance_field(grid, position)
    h, w = grid.free.shape
    mc = np.clip(np.floor((cov.centres[:, 0] - grid.origin[0]) / grid.resolution)
                 .astype(np.int64), 0, w - 1)
    mr = np.clip(np.floor((cov.centres[:, 1] - grid.origin[1]) / grid.resolution)
                 .astype(np.int64), 0, h - 1)
    open_ = left.copy()
    mine = open_.copy()
    known = mates[np.all(np.isfinite(mates), axis=1)]
    if len(known):
        mine &= road[mr, mc] <= nearest_field(grid, known)[mr, mc]
        if not mine.any():
            mine = open_  # (the same array: narrowing one narrows both)
    cost = road[mr, mc]
    far = cost >= p.goal_distance
    if (mine & far & np.isfinite(cost)).any():
        mine &= far
    if evidence is not None:
        cost = cost + p.evidence_weight * np.hypot(*(cov.centres - evidence).T)
    cost = np.where(mine & np.isfinite(cost), cost, np.inf)
    if not np.isfinite(cost).any():
        cost = np.where(open_, np.hypot(*(cov.centres - position).T), np.inf)
    return cov.centres[int(np.argmin(cost))]


@pytest.mark.parametrize('seed', range(6))
def test_goals_and_ways_are_the_plain_rules_with_whole_fields(seed: int) -> None:
    from dataclasses import replace

    from swarm_pso_apf.planner import distance_field, waypoint

    rng = np.random.default_rng(100 + seed)
    for trial in range(60):
        # A district of 0.5 m cells (up to 40 m x 30 m) with random pillars.
        h, w = (30, 40) if trial % 2 else (60, 80)
        free = np.ones((h, w), dtype=bool)
        for _ in range(int(rng.integers(0, h // 2))):
            r, c = rng.integers(0, h), rng.integers(0, w)
            free[r:r + int(rng.integers(2, 8)), c:c + int(rng.integers(2, 8))] = False
        origin = (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)))
        grid = planning_grid(free, origin, 0.5, 0.3)
        cov = Coverage.of(FreeGrid(free, origin, 0.5), 1.0)
        cells = np.argwhere(grid.free)
        if len(cells) < 3:
            continue
        centred = trial % 3 == 0  # robots on cell centres: many distances tie exactly

        def anywhere(cells: np.ndarray = cells, grid: FreeGrid = grid,
                     centred: bool = centred) -> np.ndarray:
            r, c = cells[rng.integers(len(cells))]
            jitter = 0.0 if centred else rng.uniform(-0.25, 0.25, 2)
            return grid.centre(int(r), int(c)) + jitter

        position = anywhere() if trial % 7 else origin + rng.uniform(0, 20, 2)  # off, at times
        ids = 6
        others = np.full((1, ids, 2), np.nan)
        for k in range(1, ids):
            if rng.random() < 0.7:
                others[0, k] = anywhere() if rng.random() < 0.8 else position + rng.normal(0, 2, 2)
        p = MotionParams(explore_cell=1.0, cover_radius=0.05,
                         goal_distance=float(rng.choice([0.5, 3.0, 6.0])), lookahead=2.0,
                         use_bounds=bool(rng.random() < 0.5),
                         evidence_weight=float(rng.choice([0.0, 2.0, 2.0, 5.0])))
        covered = rng.random((1, len(cov.centres))) < rng.choice([0.0, 0.5, 0.9, 0.99])
        ruled = rng.integers(0, 3, (1, len(cov.centres)))
        state = replace(initial_explore(cov, 1, ids, grid.free.size), covered=covered.copy(),
                        ruled_out=ruled.copy(), others=others.copy())
        has_evidence = bool(rng.random() < 0.7)
        evidence = anywhere()
        out, new = explore_step(state, [grid], cov, position[None, :], np.array([0]),
                                np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.int64),
                                np.zeros((0, 2)), evidence[None, :], np.array([has_evidence]), p)
        # The reference: the same cells covered, the same cells left, the rule on whole fields.
        seen = covered[0] | cov.near(position[None, :], p.cover_radius)
        left = ~seen
        if p.use_bounds and left.any():
            left &= ruled[0] == ruled[0][left].min()
        goal = _plain_goal(grid, cov, left, position, np.delete(others[0], 0, axis=0),
                           evidence if has_evidence else None, p)
        assert new.goal[0].tolist() == goal.tolist(), (seed, trial)
        field = distance_field(grid, goal)
        assert out[0].tolist() == waypoint(grid, field, position, goal, p.lookahead).tolist()
        assert new.goal_cell[0] == int(np.argmin(np.hypot(*(cov.centres - goal).T)))


def test_a_goal_far_beyond_the_first_reach_is_found_as_the_plain_rule_finds_it() -> None:
    # A corridor 200 m long of 0.5 m cells: alone at x = 1 (its cell's centre 1.25) with
    # evidence at x = 45.2, the cheapest uncovered cell (distance + 2 x distance to the
    # evidence) is x = 44.5: its planning cell's centre 44.75 is 43.5 m along from 1.25, plus
    # 0.25 m to the robot, plus 2 x 0.7 = 45.15 (x = 45.5: 44.75 + 0.6 = 45.35). The search
    # finds it only after doubling its reach twice (16 m, 32 m, 64 m).
    free = np.ones((2, 400), dtype=bool)
    grid = FreeGrid(free, (0.0, 0.0), 0.5)
    cov = Coverage.of(grid, 1.0)
    p = MotionParams(explore_cell=1.0, cover_radius=0.05, goal_distance=6.0, lookahead=2.0)
    _, state = explore_step(initial_explore(cov, 1, 1), [grid], cov, np.array([[1.0, 0.5]]),
                            np.array([0]), np.zeros(0, dtype=np.intp),
                            np.zeros(0, dtype=np.int64), np.zeros((0, 2)),
                            np.array([[45.2, 0.5]]), np.array([True]), p)
    left = ~cov.near(np.array([[1.0, 0.5]]), 0.05)
    want = _plain_goal(grid, cov, left, np.array([1.0, 0.5]), np.zeros((0, 2)),
                       np.array([45.2, 0.5]), p)
    assert state.goal[0].tolist() == want.tolist() == [44.5, 0.5]
