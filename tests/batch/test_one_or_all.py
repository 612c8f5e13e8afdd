"""A node computes for one robot, the batch engine for all: both must agree bit for bit."""

from __future__ import annotations

import numpy as np
from swarm_fusion.fusion import FusionParams, fuse, hear, initial_memory, sense
from swarm_pso_apf.motion import Body, MotionParams, initial_state, motion_step
from swarm_pso_apf.pso import PsoParams


def _rows(arr: np.ndarray, i: int) -> np.ndarray:
    return arr[i:i + 1]


def test_fusion_of_all_robots_equals_fusion_robot_by_robot() -> None:
    rng = np.random.default_rng(3)
    n = 200
    readings = np.column_stack([rng.uniform(0, 0.05, n), rng.uniform(-100, -50, n),
                                rng.uniform(0, 0.01, n)])
    p = FusionParams()
    codes, v, f = fuse(readings, p)
    for i in range(n):
        c1, v1, f1 = fuse(_rows(readings, i), p)
        assert c1[0] == codes[i] and np.array_equal(v1[0], v[i]) and f1[0] == f[i]
    pos = rng.uniform(0, 30, (n, 2))
    mem, b = sense(initial_memory(pos), readings, pos, np.ones(n, dtype=bool), p)
    m = 4
    best = rng.uniform(0, 30, (n, m, 2))
    fit = np.where(rng.uniform(size=(n, m)) < 0.5, rng.uniform(0, 2, (n, m)), -np.inf)
    ids = np.tile(np.arange(m), (n, 1))
    heard = hear(mem, np.arange(n), best, fit, ids)
    for i in range(n):
        one, b1 = sense(initial_memory(_rows(pos, i)), _rows(readings, i), _rows(pos, i),
                        np.ones(1, dtype=bool), p)
        assert b1[0] == b[i] and one.personal_best_fusion[0] == mem.personal_best_fusion[i]
        h1 = hear(one, np.array([i]), best[i:i + 1], fit[i:i + 1], ids[i:i + 1])
        assert np.array_equal(h1.neighbourhood.position[0], heard.neighbourhood.position[i])
        assert h1.neighbourhood.robot_id[0] == heard.neighbourhood.robot_id[i]


def test_motion_of_all_robots_equals_motion_robot_by_robot() -> None:
    rng = np.random.default_rng(4)
    n = 60
    pose = np.column_stack([rng.uniform(0, 30, n), rng.uniform(0, 30, n),
                            rng.uniform(-np.pi, np.pi, n)])
    ranges = np.where(rng.uniform(size=(n, 16)) < 0.3, rng.uniform(0.2, 1.5, (n, 16)), np.inf)
    pb, nb = rng.uniform(0, 30, (n, 2)), rng.uniform(0, 30, (n, 2))
    blind = rng.uniform(size=n) < 0.2
    ids = np.arange(n, dtype=np.int64)
    pso, m = PsoParams(), MotionParams()
    # Unequal robots: every per-robot quantity is a row of the body.
    body = Body(rng.uniform(0.15, 0.5, n), rng.uniform(0.5, 1.5, n), rng.uniform(1.0, 3.0, n))
    state_all = initial_state(pose, pso)
    states = [initial_state(_rows(pose, i), pso) for i in range(n)]
    for step in range(40):
        out = motion_step(state_all, pose, ranges, pb, nb, blind, pso, m, body, 9, ids, step)
        state_all = out.state
        for i in range(n):
            mine = Body.one(body.radius[i], body.v_max[i], body.omega_max[i])
            one = motion_step(states[i], _rows(pose, i), _rows(ranges, i), _rows(pb, i),
                              _rows(nb, i), blind[i:i + 1], pso, m, mine, 9, ids[i:i + 1], step)
            states[i] = one.state
            assert one.v[0] == out.v[i] and one.omega[0] == out.omega[i], (step, i)
            assert np.array_equal(one.expected[0], out.expected[i])
        pose = pose.copy()
        pose[:, :2] += 0.1 * np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])]) * \
            out.v[:, None]
        pose[:, 2] += 0.1 * out.omega


def test_headings_through_a_quaternion_agree_for_one_or_all() -> None:
    from swarm_pso_apf.geometry import quaternion_of, through_quaternion, yaw_of

    yaw = np.random.default_rng(5).uniform(-np.pi, np.pi, 20_000)
    batch = through_quaternion(yaw)
    node = np.array([yaw_of(0.0, 0.0, *quaternion_of(float(y))) for y in yaw])
    assert np.array_equal(batch, node)
    assert np.allclose(batch, yaw, atol=1e-12)


def test_quaternions_of_all_robots_equal_one_by_one() -> None:
    """The world fills its odometry and /tf from quaternions_of (all robots at once); each
    must be the quaternion_of the robot alone, bit for bit (the engine relies on it)."""
    from swarm_pso_apf.geometry import quaternion_of, quaternions_of

    z, w = quaternions_of(np.array([0.0, np.pi, -np.pi / 2]))  # by hand: sin, cos of yaw / 2
    assert z[0] == 0.0 and w[0] == 1.0 and z[1] == 1.0 and abs(w[1]) < 1e-15
    assert np.isclose(z[2], -np.sqrt(0.5)) and np.isclose(w[2], np.sqrt(0.5))
    yaw = np.random.default_rng(8).uniform(-np.pi, np.pi, 5_000)
    for n in (1, 3, 10, 17, 5_000):  # numpy's vector loops and their tails
        z, w = quaternions_of(yaw[:n])
        assert [(a, b) for a, b in zip(z, w, strict=True)] == \
            [quaternion_of(float(y)) for y in yaw[:n]]


def test_repulsion_of_all_robots_equals_repulsion_robot_by_robot() -> None:
    from swarm_pso_apf.apf import repulsion
    from swarm_pso_apf.geometry import SENSOR_ANGLES

    rng = np.random.default_rng(6)
    for n in (1, 2, 3, 17, 500):
        ranges = np.where(rng.uniform(size=(n, 16)) < 0.5, rng.uniform(0.0, 2.0, (n, 16)),
                          np.inf)
        headings = rng.uniform(-np.pi, np.pi, n)
        batch = repulsion(ranges, headings, 1.5, 0.7)
        for i in range(n):
            one = repulsion(_rows(ranges, i), headings[i:i + 1], 1.5, 0.7)
            assert np.array_equal(one[0], batch[i])
            # Eq. 19 by hand: sensor by sensor, in Table 1's order, each (S_R - S_ij) away.
            fx = fy = 0.0
            for j in range(16):
                if np.isfinite(ranges[i, j]):
                    inc = 1.5 - min(ranges[i, j], 1.5)
                    a = headings[i] + SENSOR_ANGLES[j]
                    fx, fy = fx + inc * -np.cos(a), fy + inc * -np.sin(a)
                else:
                    fx, fy = fx + 0.0, fy + 0.0
            assert np.allclose(batch[i], (0.7 * fx, 0.7 * fy), rtol=1e-12, atol=1e-12)
