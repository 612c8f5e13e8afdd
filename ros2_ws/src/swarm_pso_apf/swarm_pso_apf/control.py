"""Kinematic control: from a desired planar velocity to (v, omega) (Eq. 3, 4, 8, 9, 2)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ['quaternion_of', 'steer', 'through_quaternion', 'wrap_angle', 'yaw_of']


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles wrapped into [-pi, pi)."""
    return np.asarray((angle + np.pi) % (2.0 * np.pi) - np.pi)


def steer(desired: NDArray[np.float64], headings: NDArray[np.float64],
          v_max: NDArray[np.float64] | float, omega_max: NDArray[np.float64] | float, dt: float
          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(v, omega) (N,) that move each robot along ``desired`` (N, 2) (m/s).

    Eq. 3: the heading of the desired velocity, arctan(v2 / v1) (atan2, all quadrants);
    Eq. 4: the turning angle beta from the current heading to it;
    Eq. 8, 9: v = min(v_max, |v|), omega = beta / dt, clipped to +-omega_max (Eq. 2);
    v >= 0: the speed is scaled by max(cos beta, 0), so a robot turns towards a goal behind it
    on the spot rather than reversing or sweeping a wide arc. Non-finite inputs give (0, 0).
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


# numpy's atan2 rounds differently from math.atan2 in a few per cent of cases (its own SIMD
# kernel), but the same for one value or many: the node's conversions and the batch engine's
# must both use numpy, the same expressions, for their robots to agree bit for bit.
def quaternion_of(yaw: float) -> tuple[float, float]:
    """(z, w) of the rotation by ``yaw`` about z (x = y = 0), as in nav_msgs/Odometry."""
    half = np.float64(yaw) / 2.0
    return float(np.sin(half)), float(np.cos(half))


def yaw_of(x: float, y: float, z: float, w: float) -> float:
    """Heading (rad) of a quaternion (rotation about z)."""
    fx, fy, fz, fw = (np.float64(v) for v in (x, y, z, w))
    return float(np.arctan2(2.0 * (fw * fz + fx * fy), 1.0 - 2.0 * (fy * fy + fz * fz)))


def through_quaternion(yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    """Headings (N,) after quaternion_of then yaw_of, bit for bit as a message carries them.

    The batch engine applies it so that its robots see the headings the nodes see.
    """
    half = yaw / 2.0
    z, w = np.sin(half), np.cos(half)
    zero = np.zeros_like(yaw)
    return np.asarray(np.arctan2(2.0 * (w * z + zero * zero), 1.0 - 2.0 * (zero * zero + z * z)))
