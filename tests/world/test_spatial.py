"""The spatial index and the sparse forms that replace O(N^2) checks give the same answers as
checking every pair."""

from __future__ import annotations

import math

import numpy as np
from swarm_fusion import ieee_math
from swarm_fusion.fusion import Election, elect_from_pairs
from swarm_pso_apf.geometry import hypot_against
from swarm_sim.world.maps import grid_from_rows
from swarm_sim.world.motion_kernels import _arc, _arc_step, move_coupled_serial, move_kernel
from swarm_sim.world.robots import move_robots
from swarm_sim.world.spatial import near_pairs, pairs_between


def test_near_pairs_by_hand() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0], [np.nan, 0.0], [0.0, 1.0]])
    # 0-1 at 1, 0-4 at 1, 1-4 at sqrt 2, 1-2 at 2; NaN pairs with nothing
    assert near_pairs(pts, 1.0).tolist() == [[0, 1], [0, 4], [1, 0], [4, 0]]
    assert near_pairs(pts, 1.5).tolist() == [[0, 1], [0, 4], [1, 0], [1, 4], [4, 0], [4, 1]]
    assert len(near_pairs(pts[:1], 5.0)) == 0


def test_pairs_between_by_hand() -> None:
    a = np.array([[0.0, 0.0], [10.0, 0.0]])
    b = np.array([[0.0, 0.0], [0.0, 2.0], [9.0, 0.0], [np.inf, 0.0]])
    assert pairs_between(a, b, 2.0).tolist() == [[0, 0], [0, 1], [1, 2]]  # distance 0 counts


def test_near_pairs_equal_brute_force() -> None:
    rng = np.random.default_rng(2)
    pts = rng.uniform(0, 20, (300, 2))
    d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    brute = np.argwhere((d <= 1.5) & ~np.eye(len(pts), dtype=bool))
    assert np.array_equal(near_pairs(pts, 1.5), brute)


def test_sparse_election_equals_the_rule_by_hand_for_any_order() -> None:
    rng = np.random.default_rng(5)
    n, p = 30, 400
    receiver = rng.integers(0, n, p)
    fit = np.where(rng.uniform(size=p) < 0.2, -np.inf, rng.integers(0, 4, p) / 4.0)
    ids = rng.integers(0, 50, p)
    pos = rng.uniform(0, 9, (p, 2))
    current = Election(np.zeros((n, 2)), np.full(n, 0.3), np.full(n, -1))
    got = elect_from_pairs(current, receiver, pos, fit, ids)
    for r in range(n):
        mine = [k for k in range(p) if receiver[k] == r and math.isfinite(fit[k])]
        if not mine or max(fit[k] for k in mine) <= 0.3:
            assert got.robot_id[r] == -1 and got.fusion[r] == 0.3
            continue
        top = max(fit[k] for k in mine)
        win = min((k for k in mine if fit[k] == top), key=lambda k: (ids[k], k))
        assert got.fusion[r] == top and got.robot_id[r] == ids[win]
        assert got.position[r].tolist() == pos[win].tolist()


def test_crowd_of_robots_never_overlaps_and_stops_at_contact() -> None:
    # 200 robots driving at full speed through each other in an open 20 m x 20 m room: the
    # pairs the index leaves out are too far apart to touch, so no disc ever enters another.
    grid = grid_from_rows(['0' * 20] * 20, 1.0)
    rng = np.random.default_rng(8)
    side = np.linspace(1.0, 19.0, 15)
    gx, gy = np.meshgrid(side, side)
    poses = np.column_stack([gx.ravel(), gy.ravel(), rng.uniform(-np.pi, np.pi, gx.size)])
    radii = np.full(len(poses), 0.3)
    contacts = 0
    for _ in range(60):
        out = move_robots(grid, poses, radii, np.ones(len(poses)), rng.uniform(-2, 2, len(poses)),
                          0.1)
        d = np.hypot(*(out.poses[:, None, :2] - out.poses[None, :, :2]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 0.6 - 1e-12
        contacts += int(out.robot_contact.sum())
        poses = out.poses
    assert contacts > 0  # the crowd did push against itself


def test_pairs_between_equal_brute_force_with_gaps_clusters_and_far_points() -> None:
    rng = np.random.default_rng(9)
    for case in range(40):
        a = rng.uniform(0, 30, (int(rng.integers(0, 40)), 2))
        b = rng.uniform(0, 30, (int(rng.integers(1, 40)), 2))
        if case % 4 == 0 and len(a):
            a[0] = np.nan  # near nothing
        if case % 5 == 0:
            b[:] = b[0]  # every point of b in one place: one cell
        if case % 7 == 0:
            b[-1] = (1e6, -1e6)  # one point far away: coarse cells, still exact
        reach = float(rng.choice([0.0, 0.7, 4.0, 100.0]))
        d = np.hypot(*(a[:, None] - b[None]).transpose(2, 0, 1)) if len(a) else np.zeros((0, 0))
        brute = np.argwhere(d <= reach) if len(a) else np.zeros((0, 2))
        assert np.array_equal(pairs_between(a, b, reach).reshape(-1, 2), brute), case
    assert len(pairs_between(np.zeros((2, 2)), np.zeros((2, 2)), math.nan)) == 0
    assert len(near_pairs(np.full((3, 2), np.inf), 1.0)) == 0


def test_free_robots_step_as_they_would_among_the_coupled() -> None:
    # move_kernel steps the robots that can touch another together and the others each on its
    # own: every robot's pose, substeps and stops must be what stepping all of them together
    # gives (the substep loop of before the split), in crowds with contacts and walls.
    grid = grid_from_rows(['1' * 12] + ['1' + '0' * 10 + '1'] * 10 + ['1' * 12], 1.0)
    rng = np.random.default_rng(21)
    occ, ox, oy, res = grid.kernel_args
    for _ in range(30):
        n = int(rng.integers(2, 80))
        poses = np.column_stack([rng.uniform(1.3, 10.7, n), rng.uniform(1.3, 10.7, n),
                                 rng.uniform(-np.pi, np.pi, n)])
        radii = rng.uniform(0.1, 0.3, n)
        v, omega = rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n)
        moving = rng.random(n) > 0.1
        near_wall = moving & (rng.random(n) > 0.2)
        pairs = near_pairs(poses[:, :2], 0.9)
        first = np.zeros(n + 1, dtype=np.intp)
        np.add.at(first, pairs[:, 0] + 1, 1)
        first = np.cumsum(first).astype(np.intp)
        others = pairs[:, 1].astype(np.intp)
        substeps = 16
        split = move_kernel(occ, ox, oy, res, poses, radii, v, omega, 0.1, substeps, moving,
                            near_wall, first, others)
        current, done = poses.copy(), np.zeros(n)
        wall, robot = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        move_coupled_serial(occ, ox, oy, res, radii, v, omega, 0.1 / substeps, substeps,
                            near_wall, first, others, np.flatnonzero(moving), moving.copy(),
                            current, done, wall, robot)
        assert np.array_equal(split[0], current)
        assert np.array_equal(split[1], done / substeps)
        assert np.array_equal(split[2], wall) and np.array_equal(split[3], robot)


def test_hypot_against_compares_as_the_hypot() -> None:
    # 3-4-5: the distance is exactly 5, one ulp either side of it the limit decides.
    below, above = math.nextafter(5.0, 0.0), math.nextafter(5.0, 10.0)
    for limit, lt, le in ((5.0, False, True), (below, False, False), (above, True, True)):
        d = hypot_against(3.0, 4.0, limit)
        assert (d < limit, d <= limit, d > limit, d >= limit) == (lt, le, not le, not lt)
    # Clear cases stand in with 0 or inf; NaN, inf and extreme limits take the hypot itself.
    assert hypot_against(0.3, 0.4, 1.0) == 0.0 and hypot_against(3.0, 4.0, 1.0) == math.inf
    assert math.isnan(hypot_against(math.nan, 1.0, 1.0))
    assert hypot_against(math.inf, math.nan, 1.0) > 1.0
    assert hypot_against(1e-200, 0.0, 1e-200) == 1e-200
    # Random distances within a few ulp of the limit, and far from it, against the project's
    # hypot, which the models call.
    compiled_hypot = ieee_math.hypot
    rng = np.random.default_rng(4)
    for _ in range(20000):
        dx, dy = rng.normal(size=2) * 10.0 ** rng.integers(-8, 8)
        h = compiled_hypot(dx, dy)
        limit = h * (1.0 + rng.choice([0.0, 1e-16, -1e-16, 3e-16, 1e-10, -1e-10, 0.5, -0.5]))
        d = hypot_against(dx, dy, limit)
        assert (d < limit, d <= limit, d > limit, d >= limit) == \
            (h < limit, h <= limit, h > limit, h >= limit)


def test_substeps_reusing_the_last_arcs_trigonometry_give_the_same_poses() -> None:
    # A robot's substeps reuse the sine and cosine of the end of the arc before where the
    # wrap left the heading as it was: every pose must be the one the arc from scratch gives,
    # across the wrap at +-pi, through headings of +0 and -0, and for straight lines.
    rng = np.random.default_rng(12)
    starts = [math.pi - 1e-3, -math.pi + 1e-3, 0.0, -0.0, 1e-300, *rng.uniform(-4, 4, 300)]
    for th0 in starts:
        for w in (2.0, -2.0, 0.0, 1e-12, float(rng.uniform(-3, 3))):
            plain = reused = (1.0, 2.0, th0)
            known, s, c = math.nan, 0.0, 0.0
            for _ in range(16):
                plain = _arc(*plain, 0.8, w, 0.1 / 16)
                *pose, known, s, c = _arc_step(*reused, 0.8, w, 0.1 / 16, known, s, c)
                reused = tuple(pose)
                assert np.array_equal(np.array(plain), np.array(reused)), (th0, w)
                assert [math.copysign(1.0, p) for p in plain] == \
                    [math.copysign(1.0, p) for p in reused]
