"""swarm_pso_apf: extended PSO (Eq. 7), kinematic control (Eq. 3-9), sensor-based APF (Eq. 19),
escape from local minima and the figure scenarios (Figs. 12, 13)."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from swarm_pso_apf.apf import attraction, repulsion, scan_to_sensors
from swarm_pso_apf.control import steer
from swarm_pso_apf.motion import Body, MotionParams, initial_state, motion_step
from swarm_pso_apf.pso import PsoParams, decay_inertia, pso_step
from swarm_sim.paper import fig12, fig13


def test_pso_eq7_by_hand() -> None:
    p = PsoParams(c1=1.0, c2=2.0, gain=0.5)
    v, x = pso_step(np.array([[1.0, 0.0]]), np.zeros((1, 2)), np.array([[2.0, 0.0]]),
                    np.array([[0.0, 4.0]]), np.array([0.5]), np.array([[0.5, 0.25]]), p,
                    dt=0.1, v_max=10.0)
    # v(t+1) = 0.5 (1, 0) + 1 * 0.5 (2, 0) + 2 * 0.25 (0, 4) = (1.5, 2)
    # v(t+dt) = (1, 0) + 0.5 ((1.5, 2) - (1, 0)) = (1.25, 1.0); x' = x + 0.1 v = (0.125, 0.1)
    assert v[0].tolist() == pytest.approx([1.25, 1.0])
    assert x[0].tolist() == pytest.approx([0.125, 0.1])
    v, _ = pso_step(np.array([[1.0, 0.0]]), np.zeros((1, 2)), np.array([[2.0, 0.0]]),
                    np.array([[0.0, 4.0]]), np.array([0.5]), np.array([[0.5, 0.25]]), p,
                    dt=0.1, v_max=1.0)
    assert math.hypot(*v[0]) == pytest.approx(1.0)  # clipped to v_max, direction kept
    assert v[0, 1] / v[0, 0] == pytest.approx(1.0 / 1.25)


def test_inertia_decays_by_c3_and_stops_at_its_floor() -> None:
    p = PsoParams(inertia=0.9, inertia_decay=0.5, inertia_floor=0.4)
    z = np.array([0.9])
    z = decay_inertia(z, p)
    assert z[0] == pytest.approx(0.45)
    for _ in range(5):
        z = decay_inertia(z, p)
    assert z[0] == pytest.approx(0.4)


def test_steer_turns_on_the_spot_towards_a_goal_behind() -> None:
    v, w = steer(np.array([[-1.0, 0.01]]), np.array([0.0]), 1.0, 2.0, 0.1)
    assert v[0] == 0.0 and w[0] == pytest.approx(2.0)
    v, w = steer(np.array([[0.5, 0.0]]), np.array([0.0]), 1.0, 2.0, 0.1)
    assert v[0] == pytest.approx(0.5) and w[0] == 0.0
    v, w = steer(np.array([[3.0, 0.0]]), np.array([0.05]), 1.0, 2.0, 0.1)
    # beta = -0.05 rad: omega = beta / dt = -0.5; v = min(v_max, 3) cos(beta)
    assert w[0] == pytest.approx(-0.5) and v[0] == pytest.approx(math.cos(0.05))


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(floats, floats, floats), min_size=1, max_size=6),
       st.floats(0.01, 5.0), st.floats(0.01, 5.0))
def test_control_limits_hold_for_any_input(rows, v_max, omega_max) -> None:
    desired = np.array([r[:2] for r in rows])
    headings = np.array([r[2] for r in rows])
    with np.errstate(all='ignore'):
        v, w = steer(desired, headings, v_max, omega_max, 0.1)
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(w))
    assert np.all((v >= 0) & (v <= v_max)) and np.all(np.abs(w) <= omega_max)


@settings(max_examples=150, deadline=None)
@given(st.lists(floats, min_size=16, max_size=16), floats, floats, floats, floats, floats)
def test_motion_step_never_outputs_non_finite_or_out_of_limit(rays, x, y, th, bx, by) -> None:
    m = MotionParams()
    body = Body.one(radius=0.3, v_max=0.8, omega_max=1.5)
    pose = np.array([[x, y, th]])
    with np.errstate(all='ignore'):
        out = motion_step(initial_state(np.zeros((1, 3)), PsoParams()), pose, np.array([rays]),
                          np.array([[bx, by]]), np.array([[by, bx]]), np.array([False]),
                          PsoParams(), m, body, 1, np.array([0]), 3)
    assert np.isfinite(out.v[0]) and np.isfinite(out.omega[0])
    assert 0 <= out.v[0] <= 0.8 and abs(out.omega[0]) <= 1.5


def test_a_wall_on_the_left_pushes_right() -> None:
    ranges = np.full((1, 16), np.inf)
    ranges[0, 11] = 0.5  # sensor 12: +pi/2, the robot's left
    f = repulsion(ranges, np.array([0.0]), sensor_range=1.5, gain=2.0)
    # dS = S_R - S = 1.0 along the sensor, pointing away: (0, -1) times gain 2
    assert f[0].tolist() == pytest.approx([0.0, -2.0])
    f = repulsion(ranges, np.array([math.pi / 2]), sensor_range=1.5, gain=2.0)  # facing +y
    assert f[0].tolist() == pytest.approx([2.0, 0.0])  # its left is -x: pushed to +x


def test_without_obstacles_the_force_is_the_attraction_alone() -> None:
    expected, pos = np.array([[1.1, 2.0]]), np.array([[1.0, 2.0]])
    none = np.full((1, 16), np.inf)
    f = attraction(expected, pos, 1.0, 0.1) + repulsion(none, np.array([0.3]), 1.5, 0.6)
    assert f.tolist() == attraction(expected, pos, 1.0, 0.1).tolist()
    assert f[0].tolist() == pytest.approx([1.0, 0.0])  # (x' - x) / dt


def test_scan_to_sensors_keeps_table1_scans_and_resamples_others() -> None:
    r = np.arange(1.0, 17.0)
    assert scan_to_sensors(-7 * math.pi / 8, math.pi / 8, r, 0.0, 100.0).tolist() == r.tolist()
    lidar = np.full(360, 5.0)
    lidar[180] = 1.0  # straight ahead at angle 0 for angle_min -pi, 1 degree steps
    lidar[90] = np.nan
    out = scan_to_sensors(-math.pi, math.pi / 180, lidar, 0.1, 4.0)
    assert out[7] == 1.0
    assert np.isinf(out[3])  # -pi/2 sector: only 5 m (beyond range_max) and NaN


def test_blind_robot_spirals_outwards() -> None:
    m = MotionParams()
    state = initial_state(np.zeros((1, 3)), PsoParams())
    pose = np.array([[5.0, 5.0, 0.0]])
    radii = []
    for k in range(300):
        out = motion_step(state, pose, np.full((1, 16), np.inf), pose[:, :2], pose[:, :2],
                          np.array([True]), PsoParams(), m, Body.one(0.3, 1.0, 2.0), 1,
                          np.array([0]), k)
        state = out.state
        pose = pose.copy()
        pose[0, :2] = out.expected[0]  # an ideal robot that reaches its expected position
        radii.append(math.dist(pose[0, :2], (5.0, 5.0)))
    assert radii[-1] > radii[100] > radii[10] > 0
    assert radii[-1] > 2 * m.spiral_spacing


def test_fig13_every_case_is_reached_including_the_u_trap() -> None:
    for escape in ('wall_follow', 'random_walk'):
        results = fig13.simulate(escape)
        for name, (_, r) in results.items():
            assert r.reached[0], (escape, name)
            assert r.wall_contacts == 0, (escape, name)
            assert r.min_wall_clearance[0] > 0


def test_u_trap_is_a_real_local_minimum_for_the_plain_field() -> None:
    # Without the escape (a stuck window longer than the run) the robot stays in the trap:
    # the escape is what reaches the goal, not the field alone.
    grid = fig13.case_map(fig13.CASES['u_trap'])
    from swarm_sim.batch.drive import drive_to_goals
    m = MotionParams(sensor_range=1.5, stuck_window=10_000, min_force=0.0)
    r = drive_to_goals(grid, fig13.START.copy(), fig13.BODY, fig13.GOAL, m, max_steps=800)
    assert not r.reached[0]


def test_fig12_robots_pass_without_contact_and_both_arrive() -> None:
    _, r, _ = fig12.simulate()
    assert r.reached.tolist() == [True, True]
    assert r.robot_contacts == 0 and r.wall_contacts == 0
    assert r.min_robot_gap > 0


def test_fig12_and_fig13_commands_write_their_files(tmp_path: Path) -> None:
    for fig in ('fig12', 'fig13'):
        out = subprocess.run(['swarm', 'paper', fig, '--out', str(tmp_path)],
                             capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / 'fig12.json').read_text())
    assert summary['contacts'] == 0 and summary['reached'] == [True, True]
    assert summary['min_gap_m'] > 0
    lines = (tmp_path / 'fig13.csv').read_text().splitlines()
    assert lines[0] == 'case,reached,steps,path_length_m,min_clearance_m,contacts'
    assert len(lines) == 4 and all(',True,' in line and line.endswith(',0') for line in lines[1:])
    assert (tmp_path / 'fig12.png').exists() and (tmp_path / 'fig13.png').exists()
