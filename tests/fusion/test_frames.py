"""The readings a plug-in strategy is given in the map frame: the anemometer's wind turned by
the robot's heading, by hand; no reading, no value."""

from __future__ import annotations

import math

import numpy as np
from swarm_fusion.frames import raw_readings, wind_in_map, yaw_of


def test_the_wind_turns_with_the_heading() -> None:
    # Heading north (pi/2), 1 m/s on its nose (base x = -1): the air moves south in the map.
    # Heading east (0): the frames agree. Heading west (pi), its left (base y) points south:
    # -0.5 m/s along it is 0.5 m/s north.
    wind = np.array([[-1.0, 0.0], [0.3, -0.4], [0.0, -0.5]])
    out = wind_in_map(wind, np.array([math.pi / 2, 0.0, math.pi]))
    np.testing.assert_allclose(out, [[0.0, -1.0], [0.3, -0.4], [0.0, 0.5]], atol=1e-15)
    assert np.isnan(wind_in_map(np.array([[math.nan, math.nan]]), np.array([0.3]))).all()
    assert np.isnan(wind_in_map(np.array([[1.0, 0.0]]), np.array([math.nan]))).all()


def test_the_heading_of_a_quaternion() -> None:
    half = math.pi / 8  # a quarter turn about z: (0, 0, sin(pi/4), cos(pi/4))
    assert math.isclose(yaw_of(0.0, 0.0, math.sin(2 * half), math.cos(2 * half)),
                        math.pi / 2, rel_tol=1e-15)
    assert yaw_of(0.0, 0.0, 0.0, 1.0) == 0.0


def test_a_robot_without_a_fresh_reading_has_none() -> None:
    readings = np.array([[0.002, -71.0, 0.01, 1.0, 0.0], [0.003, -math.inf, 0.0, 0.0, 2.0],
                         [0.004, -60.0, 0.5, 1.0, 1.0]])
    rssi, sound, wind = raw_readings(readings, np.array([True, True, False]),
                                     np.array([0.0, -math.pi / 2, 0.0]))
    assert rssi[0] == -71.0 and rssi[1] == -math.inf and math.isnan(rssi[2])
    assert sound[0] == 0.01 and sound[1] == 0.0 and math.isnan(sound[2])
    # heading south: base y (its left) is east
    np.testing.assert_allclose(wind[:2], [[1.0, 0.0], [2.0, 0.0]], atol=1e-15)
    assert np.isnan(wind[2]).all()
