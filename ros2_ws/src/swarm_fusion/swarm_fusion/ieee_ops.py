"""The exact operations the project's elementary functions are built on, besides IEEE-754's
own (+, -, *, /, sqrt): a floor as a double, a double's binary exponent, and scaling by a
power of two rounded once (:mod:`swarm_fusion.ieee_math`)."""

from __future__ import annotations

import math

import numpy as np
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
#: 2^k for k from -1074 (the least subnormal) to 1023, each exact: one product by one of them is
#: v 2^k rounded once, as ldexp gives it, at the cost of a multiplication.
_POW2 = np.array([math.ldexp(1.0, k) for k in range(-1074, 1024)])


@njit(cache=True)
def scale2(v: float, k: int) -> float:
    """v 2^k, rounded once for a v of magnitude within [2^-50, 2^50] (the functions here pass
    one near 1), +-inf on overflow (where Python's ldexp would raise)."""
    if k > 1023:
        v *= _TWO_1000  # exact
        k = min(k - 1000, 1023)
    elif k < -1074:
        v *= _TWO_M1000  # exact while v 2^-1000 is normal
        k = max(k + 1000, -1074)
    return float(v * _POW2[k + 1074])
