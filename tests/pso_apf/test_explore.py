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


def test_far_from_a_bound_a_robot_with_evidence_climbs_it_by_pso_and_covers_once_confined(
) -> None:
    from swarm_pso_apf.explore import Climb
    from swarm_pso_apf.keyed_random import Stream, uniform
    from swarm_pso_apf.pso import PsoParams

    # An open 20 m x 20 m room of 1 m cells; robot 0 at (10, 10), its own best at (11, 10),
    # the evidence (neighbourhood best) at (15, 12). 400 m^2 of uncovered cells: more than a
    # climb_area of 100 m^2, so its goal is Eq. 7's expected position.
    free = np.ones((20, 20), dtype=bool)
    grids = [planning_grid(free, (0.0, 0.0), 1.0, 0.0)]
    cov = Coverage.of(FreeGrid(free, (0.0, 0.0), 1.0), 1.0)
    pso = PsoParams()
    p = MotionParams(explore_cell=1.0, cover_radius=1.5, climb_area=100.0)
    x, pb, nb = np.array([10.0, 10.0]), np.array([11.0, 10.0]), np.array([15.0, 12.0])
    climb = Climb(pso, pb[None, :], seed=7, step=3)
    none = np.zeros(0)
    _, state = explore_step(initial_explore(cov, 1, 1), grids, cov, x[None, :], np.array([0]),
                            np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.int64),
                            np.zeros((0, 2)), nb[None, :], np.array([True]), p,
                            x[None, :], np.array([np.inf]), none, climb)
    r = uniform(7, np.array([0]), 3, Stream.PSO, 3)[0]
    # Eq. 7 from rest: v = K (c1 r1 (pb - x) + c2 r2 (nb - x)), |v| <= max_step; goal x + v.
    v = pso.gain * (pso.c1 * r[0] * (pb - x) + pso.c2 * r[1] * (nb - x))
    v = v * min(1.0, pso.max_step / float(np.hypot(*v)))
    assert state.climbing.tolist() == [True]
    assert state.goal[0] == pytest.approx(x + v, abs=1e-12)
    assert state.inertia[0] == pytest.approx(pso.inertia * pso.inertia_decay)
    # A bound of 2 m at (15, 12) leaves about pi (2 + 1.5)^2 = 38 m^2: it covers those instead.
    _, state = explore_step(state, grids, cov, x[None, :], np.array([0]),
                            np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.int64),
                            np.zeros((0, 2)), nb[None, :], np.array([True]), p,
                            nb[None, :], np.array([2.0]), none, climb)
    assert state.climbing.tolist() == [False]
    assert np.hypot(*(state.goal[0] - nb)) <= 3.5
