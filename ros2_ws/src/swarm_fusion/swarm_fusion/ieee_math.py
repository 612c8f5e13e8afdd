"""Elementary functions of the project's own, the same bits on every IEEE-754 machine.

numpy picks its loops for ``exp``, ``log``, ``arctan2``, powers ... by CPU (AVX-512 with SVML,
AVX2, baseline), and the C library picks its own (glibc has FMA variants): their last bits
differ from one CPU to another, which a run's chaos grows into another outcome. The functions
here are built only from the operations IEEE-754 rounds exactly (+, -, *, /, sqrt,
comparisons), ``frexp`` (a double's exponent and mantissa, exact) and products by powers of
two (exact, or rounded once), compiled without fast-math, so without fused multiply-adds: the
same inputs give the same bits on x86-64 of any generation and on aarch64, and in pure Python
(Python floats are IEEE doubles), which ``tests/fusion/test_ieee_math.py`` checks bit for bit.
:mod:`swarm_fusion.ieee_arrays` applies them to arrays.

The algorithms are the classic ones of Sun's fdlibm (argument reduction by a multiple of
ln 2 or pi/2 split in two or three parts, minimax polynomials; their published coefficients)
and, for ``pow``, a double-double logarithm. Accuracy, measured against mpmath at 120 bits on
the test's inputs (ulps of the exact result; ``docs/reproducibility.md``):

=========  ================================================  ===========
function   domain                                            max error
=========  ================================================  ===========
exp        all finite x                                      < 1 ulp
log        x > 0                                             < 1 ulp
log10      x > 0                                             < 1.5 ulps
log1p      x > -1                                            < 3 ulps
expm1      all finite x                                      < 3 ulps
pow        x > 0, |y log2 x| < 1000; x < 0 with integer y    < 2 ulps
atan2      all                                               < 1.5 ulps
sin, cos   |x| < 2^20 pi/2 (about 1.6e6)                     < 1 ulp
hypot      all                                               < 1.5 ulps
=========  ================================================  ===========

Beyond the sine's and cosine's domain the argument reduction loses bits (the results are still
the same everywhere, not accurate); the models pass them headings within [-pi, pi]. Results
that are subnormal may carry one more rounding (within 1 ulp of the subnormal spacing).
Special values follow C99's Annex F (signed zeros, infinities, NaN).
"""

from __future__ import annotations

import math

from numba import njit

from swarm_fusion.ieee_ops import exponent, floor_float, scale2
from swarm_fusion.ieee_trig import atan, atan2, cos, sin

__all__ = [
    'atan',
    'atan2',
    'cos',
    'exp',
    'expm1',
    'hypot',
    'log',
    'log1p',
    'log10',
    'pow',
    'sin',
]

_INF = math.inf
_NAN = math.nan
_SQRT_HALF = 0.70710678118654757  # below it a mantissa is doubled: [sqrt(1/2), sqrt(2))

# --- exp (fdlibm e_exp.c) ----------------------------------------------------------------------
_O_THRESHOLD = 7.09782712893383973096e+02
_U_THRESHOLD = -7.45133219101941108420e+02
_LN2_HI = 6.93147180369123816490e-01  # ln 2 in two parts: the first exact times any k < 2^20
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00
_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08


@njit(cache=True)
def exp(x: float) -> float:
    """e**x."""
    if x != x:
        return x
    if x > _O_THRESHOLD:
        return _INF
    if x < _U_THRESHOLD:
        return 0.0
    if abs(x) < 3.725290298461914e-09:  # 2^-28: 1 + x is e**x rounded
        return 1.0 + x
    k = floor_float(_INV_LN2 * x + 0.5)
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    if k == 0:
        return 1.0 - ((r * c) / (c - 2.0) - r)
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return scale2(y, int(k))


# --- log (fdlibm e_log.c) ----------------------------------------------------------------------
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01


@njit(cache=True)
def _log_parts(x: float) -> tuple[float, float, float, float]:
    """For a finite x > 0: (k, f, hfsq, s*(hfsq + R)) with x = 2^k (1 + f), 1 + f in
    [sqrt(1/2), sqrt(2)), so that log(1 + f) = f - (hfsq - s*(hfsq + R))."""
    m, e = math.frexp(x)
    if m < _SQRT_HALF:
        m *= 2.0
        e -= 1
    f = m - 1.0  # exact (Sterbenz)
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    return float(e), f, hfsq, s * (hfsq + (t1 + t2))


@njit(cache=True)
def log(x: float) -> float:
    """The natural logarithm; -inf at 0, NaN below."""
    if x != x or x == _INF:
        return x
    if x < 0.0:
        return _NAN
    if x == 0.0:
        return -_INF
    k, f, hfsq, tail = _log_parts(x)
    if f == 0.0:
        return k * _LN2_HI + k * _LN2_LO
    return k * _LN2_HI - ((hfsq - (tail + k * _LN2_LO)) - f)


_IVLN10 = 4.34294481903251816668e-01
_LOG10_2HI = 3.01029995663611771306e-01
_LOG10_2LO = 3.69423907715893078616e-13


@njit(cache=True)
def log10(x: float) -> float:
    """The base-10 logarithm (fdlibm e_log10.c's reduction)."""
    if not 0.0 < x < _INF:  # NaN, 0, below, inf: the special values are log's
        return log(x)
    m, e = math.frexp(x)  # x = m 2^e, m in [0.5, 1)
    if e > 0:  # the mantissa in [1, 2) for x >= 1, in [0.5, 1) below: no cancellation
        m, e = 2.0 * m, e - 1
    y = float(e)
    z = y * _LOG10_2LO + _IVLN10 * log(m)
    return z + y * _LOG10_2HI


@njit(cache=True)
def log1p(x: float) -> float:
    """log(1 + x), accurate near 0 (log(u) x / (u - 1) with u = 1 + x rounded)."""
    if x != x or x == _INF:
        return x
    if x < -1.0:
        return _NAN
    if x == -1.0:
        return -_INF
    u = 1.0 + x
    if u == 1.0:
        return x
    return log(u) * (x / (u - 1.0))


@njit(cache=True)
def expm1(x: float) -> float:
    """e**x - 1, accurate near 0 ((u - 1) x / log(u) with u = e**x rounded)."""
    if x != x:
        return x
    if x > _O_THRESHOLD:
        return _INF
    if x < -40.0:
        return -1.0
    u = exp(x)
    if u == 1.0:
        return x
    um1 = u - 1.0
    if um1 == -1.0:
        return -1.0
    return um1 * x / log(u)


# --- hypot ---------------------------------------------------------------------------------------
_HYPOT_BIG = 2.0 ** 500  # below it a^2 + b^2 cannot overflow
_HYPOT_SMALL = 2.0 ** -450  # above it b^2 is normal


@njit(cache=True)
def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) without overflow or underflow on the way: where a square could leave the
    normal range both are first scaled by a power of two (which changes no bit of the result
    elsewhere: each rounding commutes with an exact scaling)."""
    a, b = abs(x), abs(y)
    if a == _INF or b == _INF:
        return _INF
    if a != a or b != b:
        return _NAN
    if a < b:
        a, b = b, a
    if b == 0.0:
        return a
    if a < _HYPOT_BIG and b > _HYPOT_SMALL:
        return math.sqrt(a * a + b * b)
    e = exponent(a)
    a = scale2(a, -e)  # [0.5, 1)
    b = scale2(b, -e)
    return scale2(math.sqrt(a * a + b * b), e)


# --- pow: a double-double log2, then 2^(y log2 x) ----------------------------------------------
_SPLIT = 134217729.0  # 2^27 + 1 (Veltkamp)
_INV_LN2_HI = 1.4426950408889634  # 1/ln 2 in two doubles
_INV_LN2_LO = 2.0355273740931033e-17
_LN2_D_HI = 0.6931471805599453  # ln 2 in two doubles
_LN2_D_LO = 2.3190468138462996e-17
_TWO_THIRDS_HI = 0.6666666666666666  # 2/3 in two doubles
_TWO_THIRDS_LO = 3.700743415417188e-17


@njit(cache=True)
def _two_sum(a: float, b: float) -> tuple[float, float]:
    """(s, e): s = a + b rounded, e its exact error (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True)
def _split(a: float) -> tuple[float, float]:
    """a as hi + lo, each of 26 bits (Veltkamp; |a| < 2^995)."""
    c = _SPLIT * a
    hi = c - (c - a)
    return hi, a - hi


@njit(cache=True)
def _two_prod(a: float, b: float) -> tuple[float, float]:
    """(p, e): p = a b rounded, e its exact error (Dekker; no fused multiply-add)."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@njit(cache=True)
def _log2_dd(x: float) -> tuple[float, float]:
    """log2(x) of a finite x > 0 as a double-double (hi, lo), some 70 bits or more:
    x = 2^e (1 + f), log(1 + f) = 2 atanh(s) = 2 s + 2 s^3 / 3 + ..., s = f / (2 + f)."""
    m, e = math.frexp(x)
    if m < _SQRT_HALF:
        m *= 2.0
        e -= 1
    f = m - 1.0
    d_hi, d_lo = _two_sum(2.0, f)
    s = f / d_hi
    p, pe = _two_prod(s, d_hi)
    s_lo = (((f - p) - pe) - s * d_lo) / d_hi
    # 2 s^3 / 3 in double-double, the rest of the series (2 s^5 / 5 + ...) in double.
    z, z_lo = _two_prod(s, s)
    c, c_lo = _two_prod(s, z)
    c_lo += s * z_lo
    lead, lead_lo = _two_prod(c, _TWO_THIRDS_HI)
    lead_lo += c * _TWO_THIRDS_LO + c_lo * _TWO_THIRDS_HI
    rest = c * z * (2.0 / 5.0 + z * (2.0 / 7.0 + z * (2.0 / 9.0 + z * (2.0 / 11.0 + z * (
        2.0 / 13.0 + z * (2.0 / 15.0 + z * (2.0 / 17.0 + z * (2.0 / 19.0 + z * (
            2.0 / 21.0 + z * (2.0 / 23.0 + z * (2.0 / 25.0)))))))))))
    l_hi, l_lo = _two_sum(2.0 * s, lead)
    l_lo += 2.0 * s_lo + lead_lo + rest
    q, qe = _two_prod(l_hi, _INV_LN2_HI)
    qe += l_hi * _INV_LN2_LO + l_lo * _INV_LN2_HI
    t_hi, t_lo = _two_sum(float(e), q)
    return _two_sum(t_hi, t_lo + qe)


@njit(cache=True)
def _is_integer(y: float) -> bool:
    return floor_float(y) == y


@njit(cache=True)
def _is_odd(y: float) -> bool:
    """Whether the integer y is odd (every double from 2^53 up is even)."""
    return abs(y) < 9007199254740992.0 and floor_float(0.5 * y) != 0.5 * y


@njit(cache=True)
def _pow_positive(x: float, y: float) -> float:
    """x**y for a finite x > 0 and a finite y."""
    hi, lo = _log2_dd(x)
    p, pe = _two_prod(y, hi) if abs(y) < 1e290 and abs(hi) < 1e290 else (y * hi, 0.0)
    pe += y * lo
    t, t_lo = _two_sum(p, pe)
    if t != t:
        return _NAN
    if t >= 1024.0:
        return _INF
    if t <= -1080.0:
        return 0.0
    k = floor_float(t + 0.5)
    r = (t - k) + t_lo  # |r| <= 1/2 (t - k is exact)
    q, qe = _two_prod(r, _LN2_D_HI)
    qe += r * _LN2_D_LO
    v = exp(q)
    return scale2(v + v * qe, int(k))


@njit(cache=True)
def pow(x: float, y: float) -> float:
    """x**y, with C99's special values."""
    if y == 0.0 or x == 1.0:
        return 1.0
    if x != x or y != y:
        return _NAN
    ax = abs(x)
    if abs(y) == _INF:
        if ax == 1.0:
            return 1.0
        return 0.0 if (ax < 1.0) == (y > 0.0) else _INF
    odd = _is_integer(y) and _is_odd(y)
    negative = math.copysign(1.0, x) < 0.0
    if ax == _INF or x == 0.0:
        big = (ax == _INF) == (y > 0.0)  # inf**+ or 0**-: infinite
        value = _INF if big else 0.0
        return -value if negative and odd else value
    if x < 0.0:
        if not _is_integer(y):
            return _NAN
        v = _pow_positive(ax, y)
        return -v if odd else v
    return _pow_positive(x, y)
