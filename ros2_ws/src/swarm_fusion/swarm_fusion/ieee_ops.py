"""The exact operations the project's elementary functions are built on, besides IEEE-754's
own (+, -, *, /, sqrt): a floor as a double, a double's binary exponent, and scaling by a
power of two rounded once (:mod:`swarm_fusion.ieee_math`)."""

from __future__ import annotations

import math

from numba import njit

__all__ = ['exponent', 'floor_float', 'scale2']


@njit(cache=True)
def floor_float(x: float) -> float:
    """floor(x) as a double (every double of magnitude 2^52 or more is an integer)."""
    return float(math.floor(x)) if abs(x) < 4503599627370496.0 else x


@njit(cache=True)
def exponent(x: float) -> int:
    """The binary exponent of x (frexp's, which is one more than IEEE's)."""
    return math.frexp(x)[1]


_TWO_1000 = 2.0 ** 1000
_TWO_M1000 = 2.0 ** -1000


@njit(cache=True)
def scale2(v: float, k: int) -> float:
    """v 2^k, rounded once, +-inf on overflow (where Python's ldexp would raise)."""
    if k > 1000:
        return math.ldexp(v, k - 1000) * _TWO_1000
    if k < -1000:
        return math.ldexp(v, k + 1000) * _TWO_M1000
    return math.ldexp(v, k)
