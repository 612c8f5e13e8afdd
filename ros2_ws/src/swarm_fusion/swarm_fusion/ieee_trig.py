"""The sine, cosine and arc tangents of the project's own, the same bits on every CPU (fdlibm's
algorithms: see :mod:`swarm_fusion.ieee_math`, which exports them with the others)."""

from __future__ import annotations

import math

from numba import njit

from swarm_fusion.ieee_ops import floor_float

__all__ = ['atan', 'atan2', 'cos', 'sin']

_INF = math.inf
_NAN = math.nan

# --- sin, cos (fdlibm k_sin.c, k_cos.c, e_rem_pio2.c) -------------------------------------------
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
_PIO4 = 7.85398163397448278999e-01
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00  # pi/2 in three parts of 33 bits
_PIO2_1T = 6.07710050650619224932e-11
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32
_REDUCE_MAX = 1647099.3291652855  # 2^20 pi/2: the three-part reduction's domain


@njit(cache=True)
def _sin_kernel(x: float, y: float) -> float:
    """sin(x + y) for |x| <= pi/4, y the tail of x."""
    z = x * x
    v = z * x
    r = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    if y == 0.0:
        return x + v * (_S1 + z * r)
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


@njit(cache=True)
def _cos_kernel(x: float, y: float) -> float:
    """cos(x + y) for |x| <= pi/4, y the tail of x."""
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@njit(cache=True)
def _rem_pio2(x: float) -> tuple[int, float, float]:
    """(n mod 4, y0, y1): x = n pi/2 + y0 + y1, |y0 + y1| <= pi/4 (accurate for
    |x| < 2^20 pi/2)."""
    if abs(x) >= _REDUCE_MAX:  # beyond the domain: modulo a period first (finite, not accurate)
        x = x % (4.0 * _PIO2_1)
    fn = floor_float(x * _INVPIO2 + 0.5)
    r = x - fn * _PIO2_1
    w = fn * _PIO2_1T
    y0 = r - w
    ax = abs(x)
    if abs(y0) < ax * 1.52587890625e-05:  # 2^-16, cancellation: the next 33 bits of pi/2
        t = r
        w = fn * _PIO2_2
        r = t - w
        w = fn * _PIO2_2T - ((t - r) - w)
        y0 = r - w
        if abs(y0) < ax * 1.7763568394002505e-15:  # 2^-49: and the last
            t = r
            w = fn * _PIO2_3
            r = t - w
            w = fn * _PIO2_3T - ((t - r) - w)
            y0 = r - w
    y1 = (r - y0) - w
    return int(fn - 4.0 * floor_float(0.25 * fn)), y0, y1  # n mod 4


@njit(cache=True)
def _quadrant(y0: float, y1: float, q: int) -> float:
    """sin(q pi/2 + y0 + y1) for |y0 + y1| <= pi/4 and q in 0..3."""
    if q == 0:
        return _sin_kernel(y0, y1)
    if q == 1:
        return _cos_kernel(y0, y1)
    if q == 2:
        return -_sin_kernel(y0, y1)
    return -_cos_kernel(y0, y1)


@njit(cache=True)
def sin(x: float) -> float:
    """The sine of x (radians)."""
    if x != x or abs(x) == _INF:
        return _NAN if x == x else x
    if abs(x) <= _PIO4:
        if abs(x) < 7.450580596923828e-09:  # 2^-27
            return x
        return _sin_kernel(x, 0.0)
    n, y0, y1 = _rem_pio2(x)
    return _quadrant(y0, y1, n)


@njit(cache=True)
def cos(x: float) -> float:
    """The cosine of x (radians): the sine a quadrant on."""
    if x != x or abs(x) == _INF:
        return _NAN if x == x else x
    if abs(x) <= _PIO4:
        if abs(x) < 7.450580596923828e-09:
            return 1.0
        return _cos_kernel(x, 0.0)
    n, y0, y1 = _rem_pio2(x)
    return _quadrant(y0, y1, (n + 1) & 3)


# --- atan, atan2 (fdlibm s_atan.c, e_atan2.c) ---------------------------------------------------
_ATANHI = (4.63647609000806093515e-01, 7.85398163397448278999e-01,
           9.82793723247329054082e-01, 1.57079632679489655800e+00)
_ATANLO = (2.26987774529616870924e-17, 3.06161699786838301793e-17,
           1.39033110312309984516e-17, 6.12323399573676603587e-17)
_AT0 = 3.33333333333329318027e-01
_AT1 = -1.99999999998764832476e-01
_AT2 = 1.42857142725034663711e-01
_AT3 = -1.11111104054623557880e-01
_AT4 = 9.09088713343650656196e-02
_AT5 = -7.69187620504482999495e-02
_AT6 = 6.66107313738753120669e-02
_AT7 = -5.83357013379057348645e-02
_AT8 = 4.97687799461593236017e-02
_AT9 = -3.65315727442169155270e-02
_AT10 = 1.62858201153657823623e-02
_PI = 3.1415926535897931160e+00
_PI_LO = 1.2246467991473531772e-16
_PI_O_2 = 1.5707963267948965580e+00
_PI_O_4 = 7.8539816339744827900e-01


@njit(cache=True)
def atan(x: float) -> float:
    """The arc tangent of x, in [-pi/2, pi/2]."""
    if x != x:
        return x
    ax = abs(x)
    if ax >= 7.378697629483821e+19:  # 2^66: atan(x) rounds to +-pi/2
        z = _ATANHI[3] + _ATANLO[3]
        return z if x > 0.0 else -z
    i = -1
    if ax < 0.4375:
        if ax < 1.862645149230957e-09:  # 2^-29
            return x
        t = x
    elif ax < 1.1875:
        if ax < 0.6875:
            i, t = 0, (2.0 * ax - 1.0) / (2.0 + ax)
        else:
            i, t = 1, (ax - 1.0) / (ax + 1.0)
    elif ax < 2.4375:
        i, t = 2, (ax - 1.5) / (1.0 + 1.5 * ax)
    else:
        i, t = 3, -1.0 / ax
    z = t * t
    w = z * z
    s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
    s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
    if i < 0:
        return t - t * (s1 + s2)
    z = _ATANHI[i] - ((t * (s1 + s2) - _ATANLO[i]) - t)
    return z if x > 0.0 else -z


@njit(cache=True)
def atan2(y: float, x: float) -> float:
    """The angle of the point (x, y), in [-pi, pi], C99's signed zeros and infinities."""
    if x != x or y != y:
        return x + y
    if x == 1.0:
        return atan(y)
    m = (2 if math.copysign(1.0, x) < 0.0 else 0) + (1 if math.copysign(1.0, y) < 0.0 else 0)
    if y == 0.0:
        if m < 2:
            return y
        return _PI if m == 2 else -_PI
    if x == 0.0:
        return -_PI_O_2 if y < 0.0 else _PI_O_2
    if abs(x) == _INF:
        if abs(y) == _INF:
            return (_PI_O_4, -_PI_O_4, 3.0 * _PI_O_4, -3.0 * _PI_O_4)[m]
        return (0.0, -0.0, _PI, -_PI)[m]
    if abs(y) == _INF:
        return -_PI_O_2 if y < 0.0 else _PI_O_2
    t = abs(y / x)
    if t > 1.152921504606847e+18:  # 2^60 (or inf): atan is pi/2 to the last bit
        z = _PI_O_2 + 0.5 * _PI_LO
        m &= 1
    elif x < 0.0 and t < 8.673617379884035e-19:  # 2^-60
        z = 0.0
    else:
        z = atan(t)
    if m == 0:
        return z
    if m == 1:
        return -z
    if m == 2:
        return _PI - (z - _PI_LO)
    return (z - _PI_LO) - _PI
