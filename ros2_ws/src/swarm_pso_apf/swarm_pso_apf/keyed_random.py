"""Keyed, counter-based randomness: every draw is a pure function of its key.

A draw is named by ``(seed, robot, step, stream, index)``; a 64-bit mixing hash (the SplitMix64
finaliser) turns the key into a uniform number. Nothing is stateful, so a node handling one
robot and the batch engine handling all robots at once get the very same numbers for the same
key (docs/ros-graph.md, Randomness), and the order in which draws are made never
matters.

All functions broadcast ``robot`` and ``step`` against each other and append a trailing axis of
length ``n``: ``uniform(seed, robot=np.arange(N), step=k, stream=S, n=2)`` has shape (N, 2).
"""

from __future__ import annotations

import functools
import math
from enum import IntEnum

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray
from swarm_fusion.ieee_math import cos, log

from swarm_pso_apf.compiled import PARALLEL_DRAWS, parallel_for, twins

__all__ = ['SOURCE', 'Stream', 'key_array', 'key_of', 'normal', 'normal_kernel',
           'normal_picked_kernel', 'normal_streams',
           'uniform', 'uniform_at', 'uniform_streams', 'unit_of']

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
    FILAMENT_RELEASE = 13
    FILAMENT_TURBULENCE = 14
    RF_FADING = 15
    CALL_BOUT = 16
    WIND_NOISE = 17
    MISMATCH = 18


# The hash as one compiled loop (numba, integer arithmetic only: the numbers are exactly those of
# the plain numpy formulation it replaced). A draw made for one robot by a node and for the whole
# swarm by the engine goes through the same loop.


@njit(cache=True)
def _mix(z: np.uint64) -> np.uint64:
    """SplitMix64 finaliser: a bijective 64-bit avalanche hash (wrapping arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def key_of(seed: np.uint64, robot: np.uint64, step: np.uint64, stream: np.uint64) -> np.uint64:
    """The key of the draws (seed, robot, step, stream) (compiled kernels call it)."""
    h = _mix(seed * _GOLDEN + np.uint64(1))
    h = _mix(h ^ _mix(robot + _GOLDEN))
    h = _mix(h ^ _mix(step * _GOLDEN + np.uint64(2)))
    return _mix(h ^ _mix(stream + np.uint64(3) * _GOLDEN))


@njit(cache=True)
def unit_of(key: np.uint64, index: np.uint64) -> float:
    """Draw ``index`` of a key: uniform in (0, 1) (compiled kernels call it; ``index`` must be
    a uint64, as every key part: numba would mix a signed one into floating point)."""
    h = _mix(key ^ _mix(index * _GOLDEN + np.uint64(4))) >> np.uint64(11)
    return (float(h) + 0.5) * _TWO_POW_MINUS_53


def _uniform(seed: NDArray[np.uint64], robot: NDArray[np.uint64], step: NDArray[np.uint64],
             streams: NDArray[np.uint64], index: NDArray[np.uint64]) -> NDArray[np.float64]:
    """Draws (S K, J): for stream s, key k (seed, robot, step broadcast to K) at every index j
    (J,), in row s K + k."""
    k_count = max(len(seed), len(robot), len(step))
    out = np.empty((len(streams) * k_count, len(index)))
    for s in range(len(streams)):
        for k in prange(k_count):
            key = key_of(seed[k % len(seed)], robot[k % len(robot)], step[k % len(step)],
                         streams[s])
            for j in range(len(index)):
                out[s * k_count + k, j] = unit_of(key, index[j])
    return out


#: :func:`_uniform` on one core and on all (:mod:`swarm_pso_apf.compiled`).
_uniform_serial, _uniform_parallel = twins(_uniform)


def _uniform_kernel(seed: NDArray[np.uint64], robot: NDArray[np.uint64],
                    step: NDArray[np.uint64], streams: NDArray[np.uint64],
                    index: NDArray[np.uint64]) -> NDArray[np.float64]:
    """:func:`_uniform`, on all cores for a large swarm's keys."""
    k_count = max(len(seed), len(robot), len(step))
    draws = _uniform_parallel if parallel_for(k_count) else _uniform_serial
    return draws(seed, robot, step, streams, index)


@njit(cache=True)
def _uniform_at_kernel(seed: NDArray[np.uint64], robot: NDArray[np.uint64],
                       step: NDArray[np.uint64], stream: np.uint64, index: NDArray[np.uint64]
                       ) -> NDArray[np.float64]:
    """One draw per element (K,): key k at index k (all broadcast to K)."""
    k_count = max(len(seed), len(robot), len(step), len(index))
    out = np.empty(k_count)
    for k in range(k_count):
        key = key_of(seed[k % len(seed)], robot[k % len(robot)], step[k % len(step)], stream)
        out[k] = unit_of(key, index[k % len(index)])
    return out


@functools.lru_cache(maxsize=64)
def _streams(streams: tuple[int, ...]) -> NDArray[np.uint64]:
    """Stream numbers as the kernel takes them (kept: the same few every step)."""
    return np.array(streams, dtype=np.uint64)


@functools.lru_cache(maxsize=32)
def _indices(n: int) -> NDArray[np.uint64]:
    """Draw indices 0..n-1 (kept: every step of a run asks for the same few)."""
    return np.arange(n, dtype=np.uint64)


def key_array(value: int) -> NDArray[np.uint64]:
    """One key part (a seed, a step) as the compiled kernels take it: (1,) uint64 holding the
    int64's bits (what :func:`uniform` and :func:`normal` do with an int)."""
    return _as_u64(int(value))


def _as_u64(value: ArrayLike) -> NDArray[np.uint64]:
    if type(value) is int:  # the common case, fast: a scalar seed or step
        return np.array((value,), dtype=np.int64).view(np.uint64)
    arr = np.asarray(value)
    if arr.dtype.kind == 'f':
        msg = f'random keys must be integers, got {arr.dtype}'
        raise TypeError(msg)
    if arr.dtype != np.int64:
        arr = arr.astype(np.int64)
    return np.atleast_1d(arr).view(np.uint64)


def _keys(seed: ArrayLike, robot: ArrayLike, step: ArrayLike, *more: ArrayLike
          ) -> tuple[tuple[int, ...], list[NDArray[np.uint64]]]:
    """The broadcast shape of the key parts and each part flat: of length 1 or the full size
    (the kernels index them modulo their length)."""
    if not more and type(seed) is int and type(step) is int:
        if type(robot) is np.ndarray and robot.ndim == 1 and robot.dtype == np.int64:
            return robot.shape, [_as_u64(seed), robot.view(np.uint64), _as_u64(step)]  # a swarm
        if type(robot) is int:  # one key (the source's emissions)
            return (1,), [_as_u64(seed), _as_u64(robot), _as_u64(step)]
    parts = [_as_u64(v) for v in (seed, robot, step, *more)]
    if all(p.ndim == 1 for p in parts):  # fast path: 1-D parts of length 1 or L
        size = max(len(p) for p in parts)
        if all(len(p) in (1, size) for p in parts):
            return (size,), [np.ascontiguousarray(p) for p in parts]
    shape = np.broadcast_shapes(*(p.shape for p in parts))
    flat = [p.reshape(-1) if p.size == 1 else np.ascontiguousarray(
        np.broadcast_to(p, shape)).reshape(-1) for p in parts]
    return shape, flat


def uniform(seed: ArrayLike, robot: ArrayLike, step: ArrayLike, stream: int, n: int = 1
            ) -> NDArray[np.float64]:
    """Uniform numbers strictly inside (0, 1), shape ``broadcast(seed, robot, step).shape +
    (n,)``.

    Robot and step are at least 1-D in the result (a scalar robot gives a leading axis of 1);
    ``seed`` is one seed or one per element (a sweep's runs stepped together).
    """
    shape, (sd, rb, st) = _keys(seed, robot, step)
    out = _uniform_kernel(sd, rb, st, _streams((int(stream),)), _indices(n))
    return out.reshape(*shape, n)


def uniform_streams(seed: ArrayLike, robot: ArrayLike, step: ArrayLike,
                    streams: tuple[int, ...], n: int = 1) -> NDArray[np.float64]:
    """:func:`uniform` of several streams at once, shape ``(len(streams),) +
    uniform(...).shape``: one call for the draws of one step that many models make."""
    shape, (sd, rb, st) = _keys(seed, robot, step)
    out = _uniform_kernel(sd, rb, st, _streams(tuple(int(s) for s in streams)), _indices(n))
    return out.reshape(len(streams), *shape, n)


def uniform_at(seed: ArrayLike, robot: ArrayLike, step: ArrayLike, stream: int,
               index: ArrayLike) -> NDArray[np.float64]:
    """Single draws picked by index, element-wise: ``uniform_at(s, r, k, S, j)`` equals
    ``uniform(s, r, k, S, n)[..., j]`` for any n > j, without drawing the other n - 1 (seed,
    robot, step and index broadcast together)."""
    shape, (sd, rb, st, ix) = _keys(seed, robot, step, index)
    return _uniform_at_kernel(sd, rb, st, np.uint64(stream), ix).reshape(shape)


@njit(cache=True)
def _box_muller_one(u1: float, u2: float) -> float:
    """sqrt(-2 ln u1) cos(2 pi u2) (the project's own log and cos)."""
    return math.sqrt(-2.0 * log(u1)) * cos(2.0 * math.pi * u2)


def _box_muller(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`_box_muller_one` of rows ``u`` = [u1 | u2]."""
    k_count, n = u.shape[0], u.shape[1] // 2
    out = np.empty((k_count, n))
    for k in prange(k_count):
        for j in range(n):
            out[k, j] = _box_muller_one(u[k, j], u[k, n + j])
    return out


_box_muller_serial, _box_muller_parallel = twins(_box_muller)


def _picked_uniforms(seed: NDArray[np.uint64], robot: NDArray[np.uint64],
                     step: NDArray[np.uint64], stream: np.uint64, n: int,
                     rows: NDArray[np.intp], cols: NDArray[np.intp]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two uniforms of each picked normal draw (see :func:`normal_picked_kernel`)."""
    u1, u2 = np.empty(len(rows)), np.empty(len(rows))
    for p in prange(len(rows)):
        k = rows[p]
        key = key_of(seed[k % len(seed)], robot[k % len(robot)], step[k % len(step)], stream)
        u1[p] = unit_of(key, np.uint64(cols[p]))
        u2[p] = unit_of(key, np.uint64(n + cols[p]))
    return u1, u2


def _picked_box_muller(u1: NDArray[np.float64], u2: NDArray[np.float64]
                       ) -> NDArray[np.float64]:
    out = np.empty(len(u2))
    for p in prange(len(u2)):
        out[p] = _box_muller_one(u1[p], u2[p])
    return out


_picked_uniforms_serial, _picked_uniforms_parallel = twins(_picked_uniforms)
_picked_box_muller_serial, _picked_box_muller_parallel = twins(_picked_box_muller)


@njit(cache=True)
def normal_kernel(seed: NDArray[np.uint64], robot: NDArray[np.uint64],
                  step: NDArray[np.uint64], streams: NDArray[np.uint64], n: int,
                  parallel: bool) -> NDArray[np.float64]:
    """Standard normal draws (S K, n), rows as :func:`_uniform`'s: Box-Muller on the draws
    0..2n-1 of each key (compiled kernels call it; ``parallel``: on all cores). Few draws
    (below :data:`~swarm_pso_apf.compiled.PARALLEL_DRAWS`) stay on one core."""
    index = np.arange(2 * n).astype(np.uint64)
    parallel = parallel and len(streams) * max(len(seed), len(robot), len(step)) * n >= \
        PARALLEL_DRAWS
    if parallel:
        u = _uniform_parallel(seed, robot, step, streams, index)
    else:
        u = _uniform_serial(seed, robot, step, streams, index)
    if parallel:
        return _box_muller_parallel(u)
    return _box_muller_serial(u)


@njit(cache=True)
def normal_picked_kernel(seed: NDArray[np.uint64], robot: NDArray[np.uint64],
                         step: NDArray[np.uint64], stream: np.uint64, n: int,
                         rows: NDArray[np.intp], cols: NDArray[np.intp], parallel: bool
                         ) -> NDArray[np.float64]:
    """(P,) the draws ``normal_kernel(seed, robot, step, [stream], n)[rows[p], cols[p]]``
    alone, without the others of their rows: the same numbers (each draw is a function of its
    key and index), for a model that
    needs a few draws of many (the ray noise of the rays that return). Few draws (below
    :data:`~swarm_pso_apf.compiled.PARALLEL_DRAWS`) stay on one core."""
    parallel = parallel and len(rows) >= PARALLEL_DRAWS
    if parallel:
        u1, u2 = _picked_uniforms_parallel(seed, robot, step, stream, n, rows, cols)
    else:
        u1, u2 = _picked_uniforms_serial(seed, robot, step, stream, n, rows, cols)
    if parallel:
        return _picked_box_muller_parallel(u1, u2)
    return _picked_box_muller_serial(u1, u2)


def normal(seed: ArrayLike, robot: ArrayLike, step: ArrayLike, stream: int, n: int = 1
           ) -> NDArray[np.float64]:
    """Standard normal numbers (Box-Muller on two keyed uniforms), shape as :func:`uniform`.

    One compiled call (:func:`normal_kernel`).
    """
    out: NDArray[np.float64] = normal_streams(seed, robot, step, (stream,), n)[0]
    return out


def normal_streams(seed: ArrayLike, robot: ArrayLike, step: ArrayLike,
                   streams: tuple[int, ...], n: int = 1) -> NDArray[np.float64]:
    """:func:`normal` of several streams at once, shape ``(len(streams),) +
    normal(...).shape``."""
    shape, (sd, rb, st) = _keys(seed, robot, step)
    out = normal_kernel(sd, rb, st, _streams(tuple(int(s) for s in streams)), n,
                        parallel_for(max(len(sd), len(rb), len(st))))
    return out.reshape(len(streams), *shape, n)
