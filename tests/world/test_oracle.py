"""T*, the physical limit: shortest paths on hand-made maps whose length is known."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from swarm_sim.batch.batch import efficiency_stats
from swarm_sim.batch.engine import simulate
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.world.oracle import oracle_distances, oracle_steps

RES = 0.5


def _one(free: np.ndarray, start: tuple[float, float], target: tuple[float, float],
         radius: float = 0.3, capture: float = 2.0) -> float:
    return float(oracle_distances(free, (0.0, 0.0), RES, np.array([radius]),
                                  np.array([start]), target, capture)[0])


def test_a_straight_corridor_is_its_length_less_the_capture_radius() -> None:
    free = np.ones((20, 80), dtype=bool)
    # Cell centres on one row, 30 m apart: 28 m to the edge of the 2 m capture disc, in 56
    # straight moves of 0.5 m.
    assert _one(free, (5.25, 5.25), (35.25, 5.25)) == 28.0


def test_open_space_at_an_angle_is_within_the_16_neighbour_error() -> None:
    free = np.ones((80, 80), dtype=bool)
    start, target = (5.25, 5.25), (5.25 + 30 * math.cos(0.3), 5.25 + 30 * math.sin(0.3))
    straight = 30.0 - 2.0
    got = _one(free, start, target)
    # Never shorter than the straight line (less the half-cell the capture disc's edge may
    # fall inside a cell), at most 2.7 % longer (a 16-connected path's worst direction).
    assert straight - RES <= got <= straight * 1.027 + RES


def test_a_wall_is_gone_round_its_end() -> None:
    free = np.ones((60, 60), dtype=bool)  # 30 m x 30 m
    free[0:40, 29:31] = False  # a wall at x 14.5-15.5 m from y 0 to 20 m
    start, target = (5.25, 5.25), (25.25, 5.25)
    corner_a, corner_b = np.array([14.5, 20.0]), np.array([15.5, 20.0])
    # By hand: from the start to the wall's top corners, across the wall's top, down to the
    # target's capture disc. The robot's 0.3 m radius keeps it off the corners: at most about
    # 0.4 m round each, a few cells' worth of length.
    round_corners = (math.dist(start, corner_a) + 1.0 + math.dist(corner_b, target) - 2.0)
    got = _one(free, start, target)
    assert round_corners - RES <= got <= round_corners * 1.027 + 4 * RES
    assert got > 2 * 15.0  # far longer than the 18 m straight through the wall


def test_a_door_narrower_than_the_robot_closes_the_way() -> None:
    free = np.ones((40, 60), dtype=bool)  # 30 m x 20 m
    free[:, 29:31] = False  # a wall right across at x 14.5-15.5 m ...
    free[19:22, 29:31] = True  # ... with a door 1.5 m wide (y 9.5-11 m)
    start, target = (5.25, 10.25), (25.25, 10.25)
    small = _one(free, start, target, radius=0.3)
    assert 18.0 - RES <= small <= 18.0 * 1.027 + RES  # straight through the door
    assert _one(free, start, target, radius=0.8) == math.inf  # 1.6 m does not pass 1.5 m
    assert oracle_steps(np.array([math.inf]), np.array([1.0]), 0.1) == -1.0


def test_t_star_is_the_nearest_robot_at_its_own_top_speed() -> None:
    # 40 m and 20 m from the miner, at 1 m/s and 0.25 m/s, 0.1 s steps: 400 and 800 steps.
    assert oracle_steps(np.array([40.0, 20.0]), np.array([1.0, 0.25]), 0.1) == 400.0


def test_a_run_reports_t_star_and_its_efficiency(tmp_path: Path) -> None:
    data = yaml.safe_load(load_scenario('open_field').path.read_text())
    data['robots'].pop('start_region')
    data['robots'].update(count=2, v_max=[1.0, 0.5],
                          start_poses=[[30.25, 0.25, 0.0], [12.25, 0.25, 0.0]])
    data['run']['max_steps'] = 40
    path = tmp_path / 'two.yaml'
    path.write_text(yaml.safe_dump(data))
    r = simulate(load_scenario(path))
    # Robot 0: about 28.3 m at 0.1 m a step, 283 steps; robot 1: hypot(12.25, 0.25) - 2 m at
    # 0.05 m a step, 205.05 steps (the path's end at a cell centre: within 0.05 m, a step).
    assert r.oracle_steps == pytest.approx((math.hypot(12.25, 0.25) - 2.0) / 0.05, abs=1.0)
    assert not r.found
    assert r.efficiency == round(40 / r.oracle_steps, 3)  # a miss counts at the step limit


def test_median_and_p90_efficiency_count_every_run_with_a_t_star() -> None:
    rows = [{'efficiency': e} for e in (1.0, 2.0, 3.0, 4.0, 5.0, -1.0)]
    # Five runs with a T*: median 3; the 90th percentile 4 + 0.6 * (5 - 4).
    assert efficiency_stats(rows) == {'median_efficiency': 3.0, 'p90_efficiency': 4.6}
    assert efficiency_stats([{'efficiency': -1.0}]) == {'median_efficiency': '',
                                                         'p90_efficiency': ''}
