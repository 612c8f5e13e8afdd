"""Kinematic control: from a desired planar velocity to (v, omega) (Eq. 3, 4, 8, 9, 2)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays
from swarm_fusion.ieee_math import cos, hypot

from swarm_pso_apf.geometry import wrap_one

__all__ = ['aim_of', 'clip_one', 'finite_or_zero', 'steer', 'steer_one']


# Eq. 2: 0 <= v <= v_max, -omega_max <= omega <= omega_max; non-finite commands become 0.
@njit(cache=True)
def clip_one(v: float, omega: float, v_max: float, omega_max: float) -> tuple[float, float]:
    """One robot's command within the limits of Eq. 2 (NaN and inf: 0, stop)."""
    v = v if math.isfinite(v) else 0.0
    omega = omega if math.isfinite(omega) else 0.0
    return min(max(v, 0.0), v_max), min(max(omega, -omega_max), omega_max)


@njit(cache=True)
def steer_one(dx: float, dy: float, aim: float, heading: float, v_max: float,
              omega_max: float, dt: float) -> tuple[float, float]:
    """(v, omega) of one robot along the desired velocity (dx, dy) (m/s) whose direction
    ``aim`` = atan2(dy, dx) the caller computed with numpy (:func:`steer`)."""
    if not (math.isfinite(dx) and math.isfinite(dy) and math.isfinite(heading)):
        return 0.0, 0.0
    speed = hypot(dx, dy)
    if not speed > 1e-9:
        return 0.0, 0.0
    beta = wrap_one(aim - heading)
    omega = min(max(beta / dt, -omega_max), omega_max)
    return min(v_max, speed) * max(cos(beta), 0.0), omega


@njit(cache=True)
def finite_or_zero(dx: float, dy: float) -> tuple[float, float]:
    """A desired velocity as its direction is taken: (0, 0) unless both parts are finite."""
    if math.isfinite(dx) and math.isfinite(dy):
        return dx, dy
    return 0.0, 0.0


@njit(cache=True)
def _finite_rows(desired: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.empty_like(desired)
    for i in range(desired.shape[0]):
        out[i, 0], out[i, 1] = finite_or_zero(desired[i, 0], desired[i, 1])
    return out


def aim_of(desired: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) the direction of each desired velocity (N, 2) (rad), Eq. 3; 0 where it is not
    finite."""
    d = _finite_rows(np.ascontiguousarray(desired, dtype=np.float64))
    return np.asarray(ieee_arrays.atan2(d[:, 1], d[:, 0]))


@njit(cache=True)
def _steer_all(desired: NDArray[np.float64], aim: NDArray[np.float64],
               headings: NDArray[np.float64], v_max: NDArray[np.float64],
               omega_max: NDArray[np.float64], dt: float
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n = len(headings)
    v, omega = np.empty(n), np.empty(n)
    for i in range(n):
        v[i], omega[i] = steer_one(desired[i, 0], desired[i, 1], aim[i], headings[i], v_max[i],
                                   omega_max[i], dt)
    return v, omega


def steer(desired: NDArray[np.float64], headings: NDArray[np.float64],
          v_max: NDArray[np.float64] | float, omega_max: NDArray[np.float64] | float, dt: float
          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(v, omega) (N,) that move each robot along ``desired`` (N, 2) (m/s).

    Eq. 3: the heading of the desired velocity, arctan(v2 / v1) (atan2, all quadrants);
    Eq. 4: the turning angle beta from the current heading to it;
    Eq. 8, 9: v = min(v_max, |v|), omega = beta / dt, clipped to +-omega_max (Eq. 2);
    v >= 0: the speed is scaled by max(cos beta, 0), so a robot turns towards a goal behind it
    on the spot rather than reversing or sweeping a wide arc. Non-finite inputs give (0, 0).
    ``v_max`` and ``omega_max`` are one limit for all or one per robot (N,).
    """
    desired = np.ascontiguousarray(desired, dtype=np.float64)
    headings = np.ascontiguousarray(headings, dtype=np.float64)
    n = len(headings)
    return _steer_all(desired, aim_of(desired), headings,
                      np.ascontiguousarray(np.broadcast_to(np.asarray(v_max, np.float64), n)),
                      np.ascontiguousarray(np.broadcast_to(np.asarray(omega_max, np.float64), n)),
                      dt)
