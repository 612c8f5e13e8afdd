"""Sensor-based artificial potential field over the 16 proximity rays (Eq. 19, Fig. 9)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarm_pso_apf.geometry import SENSOR_ANGLES, wrap

__all__ = ['attraction', 'repulsion', 'scan_to_sensors']


# Eq. 19: F'_iG = x'_i - x_i (here divided by dt, so that forces are velocities, m/s).
def attraction(expected: NDArray[np.float64], position: NDArray[np.float64], gain: float,
               dt: float) -> NDArray[np.float64]:
    """(N, 2) attraction towards the expected position (m/s)."""
    return np.asarray(gain * (expected - position) / dt)


# Eq. 19: F'_iO = sum_j dS_ij, dS_ij = S_R - S_ij along sensor j, pointing away from the
# obstacle. No return (+inf) adds nothing.
def repulsion(ranges: NDArray[np.float64], headings: NDArray[np.float64], sensor_range: float,
              gain: float) -> NDArray[np.float64]:
    """(N, 2) repulsion from every ray's reading increment (m/s per m of increment x gain).

    Args:
        ranges: (N, 16) readings S_ij (m), +inf where nothing is in range; NaN counts as none.
        headings: (N,) robot headings (rad).
        sensor_range: S_R (m).
    """
    seen = np.isfinite(ranges)
    increment = np.where(seen, sensor_range - np.clip(np.where(seen, ranges, 0.0), 0.0,
                                                      sensor_range), 0.0)
    angles = headings[:, None] + SENSOR_ANGLES[None, :]
    # Laid out (16, 2, N), so that the sum over the sensors runs over the outer axis: sensor by
    # sensor in order, for one robot as for many (the nodes and the batch engine agree bit for
    # bit), and without the strided (N, 16, 2) reduction's cost.
    away = np.empty((ranges.shape[1], 2, len(headings)))
    away[:, 0] = (increment * -np.cos(angles)).T
    away[:, 1] = (increment * -np.sin(angles)).T
    return np.asarray(gain * np.add.reduce(away, axis=0).T)


def scan_to_sensors(angle_min: float, angle_increment: float, ranges: NDArray[np.float64],
                    range_min: float, range_max: float) -> NDArray[np.float64]:
    """The 16 Table-1 sensor readings (16,) from any planar scan (m), +inf for no return.

    A scan laid out exactly as Table 1 (16 rays from -7pi/8 in steps of pi/8) maps one to one;
    any other scan (a real robot's lidar) gives each sensor the nearest return within pi/16 of
    its direction. Readings outside [range_min, range_max] and NaN are no return (REP 117).
    """
    r = np.asarray(ranges, dtype=np.float64)
    valid = np.isfinite(r) & (r >= range_min) & (r <= range_max)
    r = np.where(valid, r, np.inf)
    if len(r) == 16 and abs(angle_min + 7 * np.pi / 8) < 1e-6 \
            and abs(angle_increment - np.pi / 8) < 1e-6:
        return r
    if len(r) == 0 or not np.isfinite(angle_increment) or angle_increment == 0:
        return np.full(16, np.inf)
    angles = angle_min + angle_increment * np.arange(len(r))
    rel = wrap(angles[None, :] - SENSOR_ANGLES[:, None])
    near = np.abs(rel) <= np.pi / 16 + 1e-9
    return np.asarray(np.where(near, r[None, :], np.inf).min(axis=1))
