"""The project's elementary functions (:mod:`swarm_fusion.ieee_math`) over arrays.

Two forms. The compiled kernels fill a contiguous 1-D output from contiguous 1-D inputs
(``exp_into(x, out)``, which may be the same array). The pure numpy layer calls the array
functions (``hypot(x, y)``, ``sin(x)``, ...), which broadcast their inputs as numpy does and
return a float64 array of the broadcast shape: the same bits as the scalar function of every
element, so a model written once in numpy and once in a kernel agrees to the last bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from swarm_fusion import ieee_math

__all__ = [
    'atan2',
    'atan2_into',
    'cos',
    'cos_into',
    'exp',
    'exp_into',
    'expm1',
    'expm1_into',
    'hypot',
    'hypot_into',
    'log',
    'log10',
    'log10_into',
    'log_into',
    'power',
    'power_by',
    'power_into',
    'sin',
    'sin_into',
]


@njit(cache=True)
def _sizes(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    if x.size != out.size:
        raise ValueError('ieee_arrays: input and output sizes differ')


@njit(cache=True)
def exp_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = e**x."""
    _sizes(x, out)
    for i in range(out.size):
        out[i] = ieee_math.exp(x[i])


@njit(cache=True)
def expm1_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = e**x - 1."""
    _sizes(x, out)
    for i in range(out.size):
        out[i] = ieee_math.expm1(x[i])


@njit(cache=True)
def log_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = log(x)."""
    _sizes(x, out)
    for i in range(out.size):
        out[i] = ieee_math.log(x[i])


@njit(cache=True)
def log10_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = log10(x)."""
    _sizes(x, out)
    for i in range(out.size):
        out[i] = ieee_math.log10(x[i])


@njit(cache=True)
def sin_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = sin(x)."""
    _sizes(x, out)
    for i in range(out.size):
        out[i] = ieee_math.sin(x[i])


@njit(cache=True)
def cos_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = cos(x)."""
    _sizes(x, out)
    for i in range(out.size):
        out[i] = ieee_math.cos(x[i])


@njit(cache=True)
def atan2_into(y: NDArray[np.float64], x: NDArray[np.float64], out: NDArray[np.float64]
               ) -> None:
    """out[:] = atan2(y, x)."""
    _sizes(y, out)
    _sizes(x, out)
    for i in range(out.size):
        out[i] = ieee_math.atan2(y[i], x[i])


@njit(cache=True)
def hypot_into(x: NDArray[np.float64], y: NDArray[np.float64], out: NDArray[np.float64]
               ) -> None:
    """out[:] = hypot(x, y)."""
    _sizes(x, out)
    _sizes(y, out)
    for i in range(out.size):
        out[i] = ieee_math.hypot(x[i], y[i])


@njit(cache=True)
def power_by(x: float, exponent: float) -> float:
    """x**exponent, with the exact shortcuts for 2, 0.5, -1, 1 and 0 (a product, sqrt, a
    reciprocal: each IEEE's rounding of the exact power, which the general algorithm may miss
    by an ulp), else :func:`swarm_fusion.ieee_math.pow`."""
    if exponent == 2.0:
        return x * x
    if exponent == 0.5 and x > 0.0:
        return math.sqrt(x)
    if exponent == -1.0:
        return 1.0 / x
    if exponent == 1.0:
        return x
    if exponent == 0.0:
        return 1.0
    return ieee_math.pow(x, exponent)


@njit(cache=True)
def power_into(x: NDArray[np.float64], y: NDArray[np.float64], out: NDArray[np.float64]
               ) -> None:
    """out[:] = x**y (:func:`power_by` of each pair)."""
    _sizes(x, out)
    _sizes(y, out)
    for i in range(out.size):
        out[i] = power_by(x[i], y[i])


def _elementwise(kernel: Callable[..., None], *inputs: ArrayLike) -> NDArray[np.float64]:
    """kernel over the broadcast inputs, as contiguous float64 copies; the broadcast shape."""
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in inputs))
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
    out = np.empty(flat[0].size)
    kernel(*flat, out)
    return out.reshape(arrays[0].shape)


def exp(x: ArrayLike) -> NDArray[np.float64]:
    """e**x of every element."""
    return _elementwise(exp_into, x)


def expm1(x: ArrayLike) -> NDArray[np.float64]:
    """e**x - 1 of every element."""
    return _elementwise(expm1_into, x)


def log(x: ArrayLike) -> NDArray[np.float64]:
    """The natural logarithm of every element."""
    return _elementwise(log_into, x)


def log10(x: ArrayLike) -> NDArray[np.float64]:
    """The base-10 logarithm of every element."""
    return _elementwise(log10_into, x)


def sin(x: ArrayLike) -> NDArray[np.float64]:
    """The sine of every element."""
    return _elementwise(sin_into, x)


def cos(x: ArrayLike) -> NDArray[np.float64]:
    """The cosine of every element."""
    return _elementwise(cos_into, x)


def atan2(y: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
    """atan2(y, x) of every broadcast pair, as np.arctan2 takes them."""
    return _elementwise(atan2_into, y, x)


def hypot(x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """hypot(x, y) of every broadcast pair."""
    return _elementwise(hypot_into, x, y)


def power(x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """x**y of every broadcast pair (:func:`power_by`)."""
    return _elementwise(power_into, x, y)

