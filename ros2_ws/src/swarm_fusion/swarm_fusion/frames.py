"""A robot's readings in the map frame: the heading of an odometry quaternion and the
anemometer's wind turned from the robot's base frame into the map's. Written once, here, for
the fusion node (which puts the wind in its state and beacons) and the batch engine (which
gives it to a plug-in strategy): both turn it with the same IEEE-reproducible sine and cosine,
so the graph's numbers are the engine's, bit for bit."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from swarm_fusion import ieee_math

__all__ = ['raw_readings', 'wind_in_map', 'yaw_of']


def yaw_of(x: float, y: float, z: float, w: float) -> float:
    """Heading (rad) of a quaternion (rotation about z)."""
    fx, fy, fz, fw = (np.float64(v) for v in (x, y, z, w))
    return float(ieee_math.atan2(float(2.0 * (fw * fz + fx * fy)),
                                 float(1.0 - 2.0 * (fy * fy + fz * fz))))


def wind_in_map(wind: NDArray[np.float64], heading: NDArray[np.float64]) -> NDArray[np.float64]:
    """The wind (N, 2) measured in each robot's base frame (x forward, y left; REP 103),
    turned into the map frame by the robots' headings (N,) (rad): (c x - s y, s x + c y).
    NaN stays NaN (no reading, no anemometer)."""
    out = np.full((len(heading), 2), math.nan)
    for i in range(len(heading)):
        x, y, t = float(wind[i, 0]), float(wind[i, 1]), float(heading[i])
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(t):
            c, s = ieee_math.cos(t), ieee_math.sin(t)
            out[i, 0], out[i, 1] = c * x - s * y, s * x + c * y
    return out


def raw_readings(readings: NDArray[np.float64], fresh: NDArray[np.bool_],
                 heading: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """What a plug-in strategy is given of a step's readings (N, 5: gas, RSSI, sound, the
    wind's x and y in the base frame) beside the fusion's gas: (RSSI (N,) in dBm, -inf for no
    burst; sound (N,); wind (N, 2) in the map frame), NaN for a robot without a fresh reading
    this step (``fresh`` False: not a sampling step, or the reading did not arrive)."""
    n = len(fresh)
    rssi, sound = np.full(n, math.nan), np.full(n, math.nan)
    wind = np.full((n, 2), math.nan)
    if n and fresh.any():
        rssi[fresh], sound[fresh] = readings[fresh, 1], readings[fresh, 2]
        turned = wind_in_map(readings[:, 3:5], heading)
        wind[fresh] = turned[fresh]
    return rssi, sound, wind
