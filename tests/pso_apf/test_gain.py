"""robust-fusion-v2's goal rule: what the way to a goal passes over, per metre, worked by hand."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from swarm_pso_apf.explore import Coverage, explore_step, initial_explore, planning_grid
from swarm_pso_apf.explore_goals import left_weight
from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import FreeGrid

# A corridor 1 m wide on 1 m cells, x 0-40 m along y 0-1; the robot at x = 10.5.
FREE = np.ones((1, 40), dtype=bool)
GRID = FreeGrid(FREE, (0.0, 0.0), 1.0)
P = MotionParams(search='explore', explore_cell=1.0, cover_radius=0.5, goal_distance=1.0,
                 gain_overhead=20.0, gain_horizon=40.0)
HERE = np.array([[10.5, 0.5]])


def _goal(p: MotionParams, heard: np.ndarray | None = None) -> tuple[float, float]:
    """The first goal of the robot at x = 10.5 with every cell covered but x = 3.5 to its
    west and x >= 18.5 to its east; ``heard``: a beacon of robot 1 from there."""
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 2)
    x = cov.centres[:, 0]
    state.covered[0] = ~((x == 3.5) | (x >= 18.5))
    heard = np.zeros((0, 2)) if heard is None else heard
    m = len(heard)
    _, state = explore_step(state, [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)], cov, HERE,
                            np.array([0]), np.zeros(m, dtype=np.intp),
                            np.ones(m, dtype=np.int64), heard, HERE, np.array([False]), p)
    return float(state.goal[0, 0]), float(state.goal[0, 1])


def test_the_nearest_rule_goes_back_for_the_one_cell_left_7_m_behind() -> None:
    # gain_overhead 0: robust-fusion's rule, the nearest cell left (7 m west against 8 m east).
    assert _goal(replace(P, gain_overhead=0.0)) == (3.5, 0.5)


def test_the_gain_rule_sweeps_the_corridor_nobody_has_seen() -> None:
    # West: the cell at 3.5, gain 1 over 7 m: 1 / (7 + 20) = 0.037. East: the goal at x passes
    # over the x - 17.5 cells from 18.5 to x, over x - 10.5 m: (x - 17.5) / (x + 9.5) grows
    # with x, the most at the corridor's end, 22 / 49 = 0.449.
    assert _goal(P) == (39.5, 0.5)
    # With no overhead the end still wins (22 / 29 against 1 / 7).
    assert _goal(replace(P, gain_overhead=1e-9)) == (39.5, 0.5)


def test_the_goal_is_no_farther_than_the_horizon() -> None:
    # The goal at x is x - 10.5 m away along the planning grid's 0.5 m cells, plus the 0.35 m
    # from the robot to its cell's centre: within 25 m up to x = 34.5 (24.35 m; 35.5 is 25.35).
    assert _goal(replace(P, gain_horizon=25.0)) == (34.5, 0.5)
    # With nothing left within the horizon but the one cell west, that is the goal, at 7.35 m.
    assert _goal(replace(P, gain_horizon=7.5)) == (3.5, 0.5)


def test_the_cells_nearer_another_robot_are_its_part_and_gain_nothing() -> None:
    # Robot 1 heard of at x = 31.5: the cells from x = 21.5 on are nearer it along the
    # corridor (the planning grid's 0.5 m cells: the robot's is 0.35 m from it, so 21.5 is
    # 11.35 m from it and 10 m from robot 1). This robot's part east is 18.5-20.5: at 20.5,
    # 3 cells over 10.35 m, 3 / 30.35 = 0.099 > 2 / 29.35 at 19.5 and 1 / 27.35 west.
    assert _goal(P, np.array([[31.5, 0.5]])) == (20.5, 0.5)


def test_what_a_cell_adds_is_the_chance_its_silence_leaves() -> None:
    covered = np.array([False, False, True, False])
    ruled_out = np.array([0, 0, 0, 1])
    exposure = np.array([2.0, -math.inf, 0.0, 0.0])
    # Seen and silent for 2 nats: exp(-2); to be searched again by going there: 1; covered, or
    # ruled out by more bounds than the fewest: 0.
    assert left_weight(covered, ruled_out, 0, True, exposure, 0) == pytest.approx(math.exp(-2.0),
                                                                                 rel=1e-15)
    assert left_weight(covered, ruled_out, 0, True, exposure, 1) == 1.0
    assert left_weight(covered, ruled_out, 0, True, exposure, 2) == 0.0
    assert left_weight(covered, ruled_out, 0, True, exposure, 3) == 0.0
    assert left_weight(covered, ruled_out, 0, False, exposure, 3) == 1.0
