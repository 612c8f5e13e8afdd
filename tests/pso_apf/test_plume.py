"""robust-fusion-v2's plume rule (``evidence_source`` 'gas', ``nearest_on_gas``), worked by
hand on a corridor: the strongest gas reading known pulls the goals, and once there is one
the robot takes the nearest cell left instead of goals by gain."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from swarm_pso_apf.errors import MotionError
from swarm_pso_apf.explore import Coverage, explore_step, initial_explore, planning_grid
from swarm_pso_apf.explore_map import Climb
from swarm_pso_apf.motion import MotionParams
from swarm_pso_apf.planner import FreeGrid

# A corridor 1 m wide on 1 m cells, x 0-40 m along y 0-1; the robot at x = 10.5, every cell
# covered but x = 3.5 to its west and x >= 18.5 to its east (as tests/pso_apf/test_gain.py).
FREE = np.ones((1, 40), dtype=bool)
GRID = FreeGrid(FREE, (0.0, 0.0), 1.0)
GAIN = MotionParams(search='explore', explore_cell=1.0, cover_radius=0.5, goal_distance=1.0,
                    gain_overhead=20.0, gain_horizon=40.0)
PLUME = replace(GAIN, evidence_source='gas', nearest_on_gas=True)
HERE = np.array([[10.5, 0.5]])


def _goal(p: MotionParams, own_gas: float, own_at: float,
          heard: tuple[float, float] | None = None) -> tuple[float, float]:
    """The first goal of the robot, its own gas reading ``own_gas`` taken at x = ``own_at``;
    ``heard``: a beacon of robot 1 from x with its gas reading. No fusion evidence."""
    cov = Coverage.of(GRID, 1.0)
    state = initial_explore(cov, 1, 2)
    x = cov.centres[:, 0]
    state.covered[0] = ~((x == 3.5) | (x >= 18.5))
    where = np.zeros((0, 2)) if heard is None else np.array([[heard[0], 0.5]])
    heard_gas = np.zeros(0) if heard is None else np.array([heard[1]])
    m = len(where)
    _, state = explore_step(state, [planning_grid(FREE, (0.0, 0.0), 1.0, 0.0)], cov, HERE,
                            np.array([0]), np.zeros(m, dtype=np.intp),
                            np.ones(m, dtype=np.int64), where, HERE, np.array([False]), p,
                            reading_at=np.array([[own_at, 0.5]]),
                            climb=Climb(7, np.array([own_gas]), heard_gas))
    return float(state.goal[0, 0]), float(state.goal[0, 1])


def test_by_gain_the_robot_sweeps_the_unseen_corridor_whatever_the_gas() -> None:
    # The fusion's evidence (none here) pulls: the corridor's far end wins, 22 / 49 against
    # 1 / 27 for the cell west (test_gain.py).
    assert _goal(GAIN, 1e-3, 4.0) == (39.5, 0.5)


def test_a_gas_reading_makes_the_nearest_cell_to_it_the_goal() -> None:
    # The reading at x = 4: the cell at 3.5 costs its 7.35 m along the planning grid plus
    # 2 x 0.5 from the reading, 8.35; the nearest east, 18.5, 8.35 + 2 x 14.5 = 37.35.
    assert _goal(PLUME, 1e-3, 4.0) == (3.5, 0.5)


def test_without_a_reading_the_plume_rule_changes_nothing() -> None:
    # No gas sensed (0: below the threshold; NaN: no reading this step): goals by gain.
    assert _goal(PLUME, 0.0, 4.0) == (39.5, 0.5)
    assert _goal(PLUME, float('nan'), 4.0) == (39.5, 0.5)


def test_the_pull_alone_keeps_goals_by_gain() -> None:
    # nearest_on_gas off: gain / (distance + 2 x distance from the reading + 20); east at x,
    # (x - 17.5) / ((x - 10.15) + 2 (x - 4) + 20) grows with x: the end, 22 / 120.35 = 0.183,
    # against 1 / 28.35 = 0.035 west.
    assert _goal(replace(PLUME, nearest_on_gas=False), 1e-3, 4.0) == (39.5, 0.5)


def test_the_strongest_reading_known_pulls_own_or_heard() -> None:
    # Robot 1 heard at x = 36 with a stronger reading: pulled to 36, a cell x of the robot's
    # own part east costs (x - 10.15) + 2 (36 - x), least at its part's far end: 22.5 (12.35 m
    # from it, 13.5 from robot 1; 23.5 is robot 1's), 39.35, against 7.35 + 2 x 32.5 west.
    assert _goal(PLUME, 1e-3, 4.0, (36.0, 5e-3)) == (22.5, 0.5)
    # A weaker one heard: its own reading at x = 4 still pulls west.
    assert _goal(PLUME, 1e-3, 4.0, (36.0, 5e-4)) == (3.5, 0.5)


def test_evidence_source_is_checked() -> None:
    with pytest.raises(MotionError, match="evidence_source must be 'fusion' or 'gas'"):
        MotionParams(evidence_source='call')
