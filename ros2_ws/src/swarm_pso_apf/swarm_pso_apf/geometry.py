"""Planar geometry every package of the swarm shares: the Table 1 sensor angles, angle
wrapping and the quaternions of nav_msgs/Odometry.

Written once here, the lowest package that needs them (the controller); the simulator's rays
and kernels import them from here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar, cast

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_fusion import ieee_arrays, ieee_math
from swarm_fusion.frames import yaw_of  # written there, for the fusion node too
from swarm_fusion.ieee_arrays import atan2_into

__all__ = ['SENSOR_ANGLES', 'hypot_against', 'odom_in_map', 'quaternion_of', 'quaternions_of',
           'through_quaternion', 'through_quaternion_kernel', 'wrap', 'wrap_angle', 'wrap_one',
           'yaw_of']

#: Table 1: sensor j (1-based) at -7pi/8 + (j - 1) pi/8 relative to the heading (rad); sensor 8
#: looks straight ahead.
SENSOR_ANGLES: NDArray[np.float64] = (-7.0 + np.arange(16, dtype=np.float64)) * (np.pi / 8.0)

A = TypeVar('A', float, NDArray[np.float64])


def wrap(angle: A) -> A:
    """An angle (a float or an array) wrapped into [-pi, pi); plain arithmetic, so that the
    compiled kernels compile this very function (``numba.njit(wrap)``)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


#: :func:`wrap` compiled (numba), for the compiled kernels of every package: the one wrap.
wrap_one = cast(Callable[[float], float], njit(cache=True)(wrap))

# Far above the rounding of dx * dx + dy * dy, of limit * limit and of the hypot (1.5 ulps:
# 3.3e-16 relative), far below any difference between two distances that matters.
_SQUARED_SLACK = 1e-9


@njit(cache=True)
def hypot_against(dx: float, dy: float, limit: float) -> float:
    """A stand-in for ``math.hypot(dx, dy)`` in a comparison with ``limit`` (``<``, ``<=``,
    ``>``, ``>=``): every comparison with ``limit`` comes out as it would with the hypot, but
    most cost no hypot (its scaling and branches, the dearest part of a contact or range
    test).

    Where dx * dx + dy * dy is below limit * limit, or above it, by far more than their rounding
    (a relative 1e-9), the distance is surely below or above ``limit``, and 0.0 or inf stand
    for it; otherwise (near the limit, a NaN, a limit whose square is not a normal number) it
    is the hypot itself. Only for comparisons: the value is not the distance."""
    squared = dx * dx + dy * dy
    bound = limit * limit
    if 1e-290 < bound < 1e290:
        if squared < bound * (1.0 - _SQUARED_SLACK):
            return 0.0
        if squared > bound * (1.0 + _SQUARED_SLACK):
            return math.inf
    return ieee_math.hypot(dx, dy)


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles (an array) wrapped into [-pi, pi)."""
    return np.asarray(wrap(np.asarray(angle, dtype=np.float64)))


# The node's conversions and the batch engine's use the same functions (the project's own,
# swarm_fusion.ieee_math) and the same expressions, for their robots to agree bit for bit.
def quaternions_of(yaw: NDArray[np.float64]) -> tuple[list[float], list[float]]:
    """(z, w) of the rotation by each ``yaw`` about z (x = y = 0), as in nav_msgs/Odometry:
    the z of every yaw, then the w."""
    half = np.asarray(yaw, dtype=np.float64) / 2.0
    return ieee_arrays.sin(half).tolist(), ieee_arrays.cos(half).tolist()


def quaternion_of(yaw: float) -> tuple[float, float]:
    """(z, w) of the rotation by one ``yaw`` (:func:`quaternions_of`)."""
    z, w = quaternions_of(np.array([yaw], dtype=np.float64))
    return z[0], w[0]


def odom_in_map(truth: NDArray[np.float64], odometry: NDArray[np.float64]
                ) -> NDArray[np.float64]:
    """Pose (x, y, yaw) of each robot's odometric frame in the map (REP 105's map -> odom):
    the planar transform T with T * odometry = truth, rows (N, 3) in, (N, 3) out.

    A robot whose odometry has not drifted has T = identity; the yaw is wrapped to
    [-pi, pi)."""
    yaw = wrap_angle(truth[:, 2] - odometry[:, 2])
    c, s = ieee_arrays.cos(yaw), ieee_arrays.sin(yaw)
    x = truth[:, 0] - (c * odometry[:, 0] - s * odometry[:, 1])
    y = truth[:, 1] - (s * odometry[:, 0] + c * odometry[:, 1])
    return np.stack([x, y, yaw], axis=1)


def through_quaternion(yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    """Headings (N,) after quaternion_of then yaw_of, bit for bit as a message carries them.

    The batch engine applies it so that its robots see (and its ground_truth.csv holds) the
    headings the nodes see.
    """
    flat = np.ascontiguousarray(yaw, dtype=np.float64).reshape(-1)
    return np.asarray(through_quaternion_kernel(flat)).reshape(np.shape(yaw))


@njit(cache=True)
def through_quaternion_kernel(yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`through_quaternion` of (N,) headings, compiled."""
    y, x = _quaternion_terms(yaw)
    atan2_into(y, x, y)
    return y


@njit(cache=True)
def _quaternion_terms(yaw: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                        NDArray[np.float64]]:
    """The two arguments of yaw_of's atan2 for the quaternions of ``yaw``, the expressions of
    quaternion_of and yaw_of (x = y = 0) as they are."""
    y, x = np.empty_like(yaw), np.empty_like(yaw)
    zero = 0.0
    for i in range(len(yaw)):
        half = yaw[i] / 2.0
        z, w = ieee_math.sin(half), ieee_math.cos(half)
        y[i] = 2.0 * (w * z + zero * zero)
        x[i] = 1.0 - 2.0 * (zero * zero + z * z)
    return y, x
