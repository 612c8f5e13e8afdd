"""Keyed, counter-based randomness: every draw is a pure function of its key.

A draw is named by ``(seed, robot, step, stream, index)``; a 64-bit mixing hash (the SplitMix64
finaliser) turns the key into a uniform number. Nothing is stateful, so a node handling one
robot and the batch engine handling all robots at once get the very same numbers for the same
key (``../shared/DESIGN.md``, Randomness), and the order in which draws are made never matters.

All functions broadcast ``robot`` and ``step`` against each other and append a trailing axis of
length ``n``: ``uniform(seed, robot=np.arange(N), step=k, stream=S, n=2)`` has shape (N, 2).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['SOURCE', 'Stream', 'normal', 'uniform', 'uniform_at']

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TWO_POW_MINUS_53 = 2.0**-53

#: The robot index used for draws that belong to the target (the emission processes).
SOURCE = 2**32 - 1


class Stream(IntEnum):
    """The independent random streams; a new use of randomness gets a new member."""

    RAY_NOISE = 1
    GAS_NOISE = 2
    RF_SHADOWING = 3
    SOUND_NOISE = 4
    RF_EMISSION = 5
    CALL_EMISSION = 6
    ODOMETRY = 7
    PSO = 8
    ESCAPE = 9
    CHANNEL_LOSS = 10
    START_POSE = 11
    SENSOR_DROPOUT = 12


def _mix(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """SplitMix64 finaliser: a bijective 64-bit avalanche hash (wrapping arithmetic).

    ``z`` is left as it is; the work is done in place on one new array (the draws of a large
    swarm are tens of thousands a step, and every temporary costs).
    """
    z = z ^ (z >> np.uint64(30))
    z *= _M1
    t = z >> np.uint64(27)
    z ^= t
    z *= _M2
    np.right_shift(z, np.uint64(31), out=t)
    z ^= t
    return z


def _as_u64(value: ArrayLike) -> NDArray[np.uint64]:
    arr = np.asarray(value)
    if arr.dtype.kind == 'f':
        msg = f'random keys must be integers, got {arr.dtype}'
        raise TypeError(msg)
    return np.atleast_1d(arr.astype(np.int64).astype(np.uint64))


def _key(seed: int, robot: ArrayLike, step: ArrayLike, stream: int) -> NDArray[np.uint64]:
    with np.errstate(over='ignore'):
        h = _mix(_as_u64(seed) * _GOLDEN + np.uint64(1))
        r, s = np.broadcast_arrays(_as_u64(robot), _as_u64(step))
        h = _mix(h ^ _mix(r + _GOLDEN))
        h = _mix(h ^ _mix(s * _GOLDEN + np.uint64(2)))
        return _mix(h ^ _mix(_as_u64(stream) + np.uint64(3) * _GOLDEN))


def _draw(key: NDArray[np.uint64], index: NDArray[np.uint64]) -> NDArray[np.float64]:
    with np.errstate(over='ignore'):
        h = _mix(key ^ _mix(index * _GOLDEN + np.uint64(4)))
    h >>= np.uint64(11)
    out = h.astype(np.float64)
    out += 0.5
    out *= _TWO_POW_MINUS_53
    return out


def uniform(seed: int, robot: ArrayLike, step: ArrayLike, stream: int, n: int = 1
            ) -> NDArray[np.float64]:
    """Uniform numbers strictly inside (0, 1), shape ``broadcast(robot, step).shape + (n,)``.

    Robot and step are at least 1-D in the result (a scalar robot gives a leading axis of 1).
    """
    key = _key(seed, robot, step, stream)
    return _draw(key[..., None], np.arange(n, dtype=np.uint64))


def uniform_at(seed: int, robot: ArrayLike, step: ArrayLike, stream: int, index: ArrayLike
               ) -> NDArray[np.float64]:
    """Single draws picked by index, element-wise: ``uniform_at(s, r, k, S, j)`` equals
    ``uniform(s, r, k, S, n)[..., j]`` for any n > j, without drawing the other n - 1 (robot,
    step and index broadcast together)."""
    key = _key(seed, robot, step, stream)
    key, idx = np.broadcast_arrays(key, _as_u64(index))
    return _draw(key, idx)


def normal(seed: int, robot: ArrayLike, step: ArrayLike, stream: int, n: int = 1
           ) -> NDArray[np.float64]:
    """Standard normal numbers (Box-Muller on two keyed uniforms), shape as :func:`uniform`."""
    u = uniform(seed, robot, step, stream, 2 * n)
    u1, u2 = u[..., :n], u[..., n:]
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
