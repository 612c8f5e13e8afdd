"""Kinematic control: from a desired planar velocity to (v, omega) (Eq. 3, 4, 8, 9, 2)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarm_pso_apf.geometry import wrap_angle

__all__ = ['steer']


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
    ok = np.all(np.isfinite(desired), axis=-1) & np.isfinite(headings)
    d = np.where(ok[:, None], desired, 0.0)
    speed = np.hypot(d[:, 0], d[:, 1])
    target = np.arctan2(d[:, 1], d[:, 0])
    beta = wrap_angle(target - np.where(ok, headings, 0.0))
    omega = np.clip(beta / dt, -np.asarray(omega_max), omega_max)
    v = np.minimum(v_max, speed) * np.maximum(np.cos(beta), 0.0)
    moving = ok & (speed > 1e-9)
    return np.where(moving, v, 0.0), np.where(moving, omega, 0.0)
