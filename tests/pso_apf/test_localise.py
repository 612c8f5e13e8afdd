"""Odometry corrected against the map (robust-fusion): the wall field, dead reckoning and the
correction, on a room whose distances are known by hand."""

from __future__ import annotations

import numpy as np
import pytest
from swarm_pso_apf.geometry import SENSOR_ANGLES
from swarm_pso_apf.localise import WallField, track

# A 3 m x 3 m room (1 m cells), walls all round (the map's edge is a wall).
ROOM = WallField.of(np.ones((3, 3), dtype=bool), (0.0, 0.0), 1.0)


def _room_ranges(x: float, y: float, heading: float) -> np.ndarray:
    """The 16 rays' exact ranges from (x, y) to the room's walls."""
    out = []
    for a in heading + SENSOR_ANGLES:
        c, s = np.cos(a), np.sin(a)
        tx = (3.0 - x) / c if c > 1e-12 else (-x / c if c < -1e-12 else np.inf)
        ty = (3.0 - y) / s if s > 1e-12 else (-y / s if s < -1e-12 else np.inf)
        out.append(min(tx, ty))
    return np.array(out)


def test_the_wall_field_is_the_signed_distance_to_the_nearest_wall() -> None:
    d, gx, gy = ROOM.at(np.array([1.2, 0.5, 2.8, 1.5]), np.array([1.4, 1.5, 1.5, 2.9]))
    # 1.2 m from the west wall (1.4 from the south); 0.5 m from the west wall; 0.2 m from the
    # east; 0.1 from the north. (On the ridge between two walls, such as the centre, the
    # sampled field is up to half a cell short: ray end points lie near walls, not there.)
    assert d == pytest.approx([1.2, 0.5, 0.2, 0.1], abs=1e-9)
    assert (gx[1], gy[1]) == pytest.approx((1.0, 0.0))  # away from the west wall
    assert (gx[2], gy[3]) == pytest.approx((-1.0, -1.0))
    # Inside a wall (the border drawn round the map) the distance is negative.
    assert ROOM.at(np.array([-0.05]), np.array([1.5]))[0][0] == pytest.approx(-0.05, abs=1e-9)


def test_dead_reckoning_moves_the_estimate_by_the_odometrys_increment_in_its_own_frame() -> None:
    none = np.full((1, 16), np.inf)
    # The odometry drove 1 m along its x axis; the estimate, heading north, moves 1 m north.
    out = track(np.array([[0.0, 0.0, np.pi / 2]]), np.array([[5.0, 5.0, 0.0]]),
                np.array([[6.0, 5.0, 0.1]]), none, ROOM)
    assert out[0] == pytest.approx([0.0, 1.0, np.pi / 2 + 0.1], abs=1e-12)


def test_a_drifted_estimate_is_pulled_back_onto_the_true_pose_by_the_rays() -> None:
    true = (1.5, 1.2, 0.3)
    rays = _room_ranges(*true)[None, :]
    drifted = np.array([[1.8, 1.0, 0.33]])  # 0.36 m and 0.03 rad off; the robot stands still
    est = drifted.copy()
    for _ in range(60):
        est = track(est, drifted, drifted, rays, ROOM)
    assert np.hypot(est[0, 0] - true[0], est[0, 1] - true[1]) < 0.02
    assert abs(est[0, 2] - true[2]) < 0.005
    # At most 5 cm and 0.02 rad per step: after one step it has moved 5 cm, not the whole way.
    one = track(drifted, drifted, drifted, rays, ROOM)
    assert np.hypot(*(one[0, :2] - drifted[0, :2])) == pytest.approx(0.05, abs=1e-9)


def test_one_robot_is_tracked_as_it_is_among_many() -> None:
    poses = np.array([[1.5, 1.2, 0.3], [0.9, 2.1, -2.0], [2.2, 0.7, 1.4]])
    rays = np.stack([_room_ranges(*p) for p in poses])
    rays[1, 3] = np.inf  # one ray sees nothing
    est = poses + np.array([[0.1, -0.05, 0.01], [-0.2, 0.1, 0.0], [0.0, 0.0, -0.02]])
    many = track(est, est, est, rays, ROOM)
    for i in range(3):
        one = track(est[i:i + 1], est[i:i + 1], est[i:i + 1], rays[i:i + 1], ROOM)
        assert one.tobytes() == many[i:i + 1].tobytes()


def test_an_increment_past_float_range_restarts_from_the_odometry() -> None:
    # Robot 0: odometry from x = -1e308 to +1e308, an increment of inf: its estimate would not
    # be finite, so it takes the odometry itself. Robot 1, moved 0.1 m, is tracked as usual.
    last = np.array([[-1e308, 1.5, 0.0], [1.0, 1.5, 0.0]])
    now = np.array([[1e308, 1.5, 0.0], [1.1, 1.5, 0.0]])
    est = np.array([[1.5, 1.5, 0.0], [1.0, 1.5, 0.0]])
    out = track(est, last, now, np.full((2, 16), np.inf), ROOM)
    assert out[0].tolist() == [1e308, 1.5, 0.0]
    assert out[1] == pytest.approx([1.1, 1.5, 0.0], abs=1e-12)


def test_the_wall_field_has_scipys_distances_on_any_grid_with_free_cells() -> None:
    from scipy import ndimage

    rng = np.random.default_rng(8)
    for _ in range(150):
        free = rng.random((int(rng.integers(1, 40)), int(rng.integers(1, 40)))) > \
            rng.uniform(0.0, 0.9)
        if not free.any():
            continue
        k = int(rng.integers(1, 5))
        field = WallField.of(free, (1.0, -2.0), 0.5, finest=0.5 / k)
        fine = np.pad(np.repeat(np.repeat(free, k, axis=0), k, axis=1), 1)
        res = 0.5 / k
        want = np.where(fine, ndimage.distance_transform_edt(fine) - 0.5,
                        -(ndimage.distance_transform_edt(~fine) - 0.5)) * res
        assert np.array_equal(field.sdf, want)
        assert field.origin == (1.0 - res, -2.0 - res)


# A roadway 8 m wide (y 4-12) and 40 m long in rock 4 m thick: from its middle a robot with
# 2 m rays sees nothing.
_ROADWAY = np.zeros((16, 40), dtype=bool)
_ROADWAY[4:12, :] = True
WIDE = WallField.of(_ROADWAY, (0.0, 0.0), 1.0)


def test_rays_that_return_nothing_keep_the_estimate_out_of_walls_it_does_not_see() -> None:
    none = np.full((1, 16), np.inf)
    # The robot is in the middle (y = 8) and sees nothing; its estimate has drifted to 1.2 m
    # from the south wall (y = 4), which it would see from there. Without a free range
    # nothing corrects it.
    drifted = np.array([[20.0, 5.2, 0.0]])
    assert track(drifted, drifted, drifted, none, WIDE).tobytes() == drifted.tobytes()
    # With 2 m: the points 2 m along the five rays that look south (-pi/4 ... -3pi/4) lie
    # 0.21-0.8 m in the wall; each pulls with its Huber weight, 0.15 m in all, so the step
    # north is 0.75 / (their weights, 2.05, + the damping, 2) = 0.185 m, capped at 5 cm;
    # straight (the rays are symmetric about the heading), its heading untouched (a free ray
    # moves the position only) ...
    one = track(drifted, drifted, drifted, none, WIDE, 2.0)
    assert one[0, 1] - 5.2 == pytest.approx(0.05, abs=1e-9)
    assert one[0, 0] == pytest.approx(20.0, abs=1e-9) and one[0, 2] == 0.0
    # ... until no point 2 m along a ray lies in a wall: y = 6 (the ray straight south),
    # and no farther: the rays cannot tell where in the free middle the robot is.
    est = drifted.copy()
    for _ in range(200):
        est = track(est, drifted, drifted, none, WIDE, 2.0)
    assert 5.97 < est[0, 1] < 6.03 and est[0, 2] == 0.0
    # A ray with no reading (NaN) says nothing.
    nan = np.full((1, 16), np.nan)
    assert track(drifted, drifted, drifted, nan, WIDE, 2.0).tobytes() == drifted.tobytes()


def test_free_rays_change_nothing_where_the_estimate_is_right() -> None:
    # In the middle, seeing nothing, with the true estimate: every point 2 m along a ray is
    # free, so the free rays add nothing: the same bits as without them, moving or not.
    est = np.array([[20.0, 8.0, 0.3]])
    last, now = np.array([[5.0, 5.0, 0.0]]), np.array([[5.1, 5.0, 0.01]])
    none = np.full((1, 16), np.inf)
    assert track(est, last, now, none, WIDE, 2.0).tobytes() == \
        track(est, last, now, none, WIDE).tobytes()
    # And in the room, where some rays return and some do not (2 m range), from the truth.
    true = (1.5, 1.2, 0.3)
    rays = _room_ranges(*true)
    rays = np.where(rays <= 2.0, rays, np.inf)[None, :]
    assert np.isinf(rays).any() and np.isfinite(rays).any()
    at = np.array([true])
    assert track(at, at, at, rays, ROOM, 2.0).tobytes() == track(at, at, at, rays, ROOM).tobytes()
