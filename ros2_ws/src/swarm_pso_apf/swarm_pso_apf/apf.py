"""Sensor-based artificial potential field over the 16 proximity rays (Eq. 19, Fig. 9)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion.ieee_math import cos, sin

from swarm_pso_apf.geometry import SENSOR_ANGLES, wrap

__all__ = ['attraction', 'attraction_one', 'repulsion', 'repulsion_one', 'scan_to_sensors']


# Written once for one robot, compiled (numba, IEEE arithmetic); the controller's compiled step
# calls these, and the functions below apply them to every robot of an array.


# Eq. 19: F'_iG = x'_i - x_i (here divided by dt, so that forces are velocities, m/s).
@njit(cache=True)
def attraction_one(ex: float, ey: float, x: float, y: float, gain: float, dt: float
                   ) -> tuple[float, float]:
    """The attraction towards the expected position (ex, ey) of a robot at (x, y) (m/s)."""
    return gain * (ex - x) / dt, gain * (ey - y) / dt


# Eq. 19: F'_iO = sum_j dS_ij, dS_ij = S_R - S_ij along sensor j, pointing away from the
# obstacle. No return (+inf) adds nothing.
@njit(cache=True)
def repulsion_one(ranges: NDArray[np.float64], heading: float, sensor_range: float,
                  gain: float) -> tuple[float, float]:
    """The repulsion of one robot's 16 readings (m/s per m of increment x gain); a reading that
    is not finite (no return, NaN) adds nothing. Summed sensor by sensor, in order.

    A sensor whose increment is 0 (no return, or none within range) adds a signed zero, which
    leaves any other sum as it is: only the sensors with an increment are evaluated (most have
    none), and with none the sum of the zeros is made as IEEE addition makes it (+0 once any
    of them is +0), so that every bit, the sign of a zero force too, is that of the sum of all
    16 terms."""
    skip = math.isfinite(heading)  # else every term is NaN: the plain sum
    fx = fy = 0.0
    terms = 0
    for j in range(len(ranges)):
        increment = _increment(ranges[j], sensor_range)
        if skip and increment == 0.0:
            continue
        angle = heading + SENSOR_ANGLES[j]
        ax, ay = increment * -cos(angle), increment * -sin(angle)
        if terms == 0:
            fx, fy = ax, ay
        else:
            fx, fy = fx + ax, fy + ay
        terms += 1
    if terms == 0:  # 16 zeros: -0 only if every one of them is -0
        fx = fy = -0.0
        for j in range(len(ranges)):
            angle = heading + SENSOR_ANGLES[j]
            increment = _increment(ranges[j], sensor_range)
            if math.copysign(1.0, fx) < 0:
                fx = fx + increment * -cos(angle)
            if math.copysign(1.0, fy) < 0:
                fy = fy + increment * -sin(angle)
            if math.copysign(1.0, fx) > 0 and math.copysign(1.0, fy) > 0:
                break
    return gain * fx, gain * fy


@njit(cache=True)
def _increment(r: float, sensor_range: float) -> float:
    """dS of one reading: S_R - S_ij, 0 for a reading that is not finite."""
    return sensor_range - min(max(r, 0.0), sensor_range) if math.isfinite(r) else 0.0


@njit(cache=True)
def _attraction_all(expected: NDArray[np.float64], position: NDArray[np.float64], gain: float,
                    dt: float) -> NDArray[np.float64]:
    out = np.empty((len(position), 2))
    for i in range(len(position)):
        out[i, 0], out[i, 1] = attraction_one(expected[i, 0], expected[i, 1], position[i, 0],
                                              position[i, 1], gain, dt)
    return out


@njit(cache=True)
def _repulsion_all(ranges: NDArray[np.float64], headings: NDArray[np.float64],
                   sensor_range: float, gain: float) -> NDArray[np.float64]:
    out = np.empty((len(headings), 2))
    for i in range(len(headings)):
        out[i, 0], out[i, 1] = repulsion_one(ranges[i], headings[i], sensor_range, gain)
    return out


def attraction(expected: NDArray[np.float64], position: NDArray[np.float64], gain: float,
               dt: float) -> NDArray[np.float64]:
    """(N, 2) attraction towards the expected position (m/s), Eq. 19."""
    return _attraction_all(np.ascontiguousarray(expected, dtype=np.float64),
                           np.ascontiguousarray(position, dtype=np.float64), gain, dt)


def repulsion(ranges: NDArray[np.float64], headings: NDArray[np.float64], sensor_range: float,
              gain: float) -> NDArray[np.float64]:
    """(N, 2) repulsion from every ray's reading increment (m/s per m of increment x gain),
    Eq. 19.

    Args:
        ranges: (N, 16) readings S_ij (m), +inf where nothing is in range; NaN counts as none.
        headings: (N,) robot headings (rad).
        sensor_range: S_R (m).
    """
    return _repulsion_all(np.ascontiguousarray(ranges, dtype=np.float64),
                          np.ascontiguousarray(headings, dtype=np.float64), sensor_range, gain)


@njit(cache=True)
def _returns_kernel(ranges: NDArray[np.float64], range_min: float, range_max: float
                    ) -> NDArray[np.float64]:
    """Each reading as it is where it is a return (finite, within [range_min, range_max]),
    else +inf (a copy)."""
    out = np.empty(len(ranges))
    for i in range(len(ranges)):
        r = ranges[i]
        out[i] = r if math.isfinite(r) and range_min <= r <= range_max else np.inf
    return out


def scan_to_sensors(angle_min: float, angle_increment: float, ranges: NDArray[np.float64],
                    range_min: float, range_max: float) -> NDArray[np.float64]:
    """The 16 Table-1 sensor readings (16,) from any planar scan (m), +inf for no return.

    A scan laid out exactly as Table 1 (16 rays from -7pi/8 in steps of pi/8) maps one to one;
    any other scan (a real robot's lidar) gives each sensor the nearest return within pi/16 of
    its direction. Readings outside [range_min, range_max] and NaN are no return (REP 117).
    """
    r = _returns_kernel(np.ascontiguousarray(ranges, dtype=np.float64), float(range_min),
                        float(range_max))
    if len(r) == 16 and abs(angle_min + 7 * np.pi / 8) < 1e-6 \
            and abs(angle_increment - np.pi / 8) < 1e-6:
        return r
    if len(r) == 0 or not np.isfinite(angle_increment) or angle_increment == 0:
        return np.full(16, np.inf)
    angles = angle_min + angle_increment * np.arange(len(r))
    rel = wrap(angles[None, :] - SENSOR_ANGLES[:, None])
    near = np.abs(rel) <= np.pi / 16 + 1e-9
    return np.asarray(np.where(near, r[None, :], np.inf).min(axis=1))
