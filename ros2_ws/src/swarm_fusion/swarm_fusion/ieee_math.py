"""Elementary functions of the project's own, the same bits on every IEEE-754 machine.

numpy picks its loops for ``exp``, ``log``, ``arctan2``, powers ... by CPU (AVX-512 with SVML,
AVX2, baseline), and the C library picks its own (glibc has FMA variants): their last bits
differ from one CPU to another, which a run's chaos grows into another outcome. The functions
here are built only from the operations IEEE-754 rounds exactly (+, -, *, /, sqrt,
comparisons) and from ``frexp`` and ``ldexp`` (exact scalings by powers of two), compiled
without fast-math, so without fused multiply-adds: the same inputs give the same bits on x86-64
of any generation and on aarch64, and in pure Python (Python floats are IEEE doubles), which
``tests/fusion/test_ieee_math.py`` checks bit for bit.

The algorithms are the classic ones of Sun's fdlibm (argument reduction by a multiple of
ln 2 or pi/2 split in two or three parts, minimax polynomials; their published coefficients)
and, for ``pow``, a double-double logarithm. Accuracy, measured against mpmath at 160 bits on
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
def _floor(x: float) -> float:
    """floor(x) as a double (every double of magnitude 2^52 or more is an integer)."""
    return float(math.floor(x)) if abs(x) < 4503599627370496.0 else x


_TWO_1000 = 2.0 ** 1000
_TWO_M1000 = 2.0 ** -1000


@njit(cache=True)
def _scale(v: float, k: int) -> float:
    """v 2^k, rounded once, +-inf on overflow (where Python's ldexp would raise)."""
    if k > 1000:
        return math.ldexp(v, k - 1000) * _TWO_1000
    if k < -1000:
        return math.ldexp(v, k + 1000) * _TWO_M1000
    return math.ldexp(v, k)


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
    k = _floor(_INV_LN2 * x + 0.5)
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    if k == 0:
        return 1.0 - ((r * c) / (c - 2.0) - r)
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return _scale(y, int(k))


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
    if x != x or x == _INF:
        return x
    if x < 0.0:
        return _NAN
    if x == 0.0:
        return -_INF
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
def _exponent(x: float) -> int:
    """The binary exponent of x (frexp's, which is one more than IEEE's)."""
    return math.frexp(x)[1]


@njit(cache=True)
def _rem_pio2(x: float) -> tuple[int, float, float]:
    """(n mod 4, y0, y1): x = n pi/2 + y0 + y1, |y0 + y1| <= pi/4 (accurate for
    |x| < 2^20 pi/2)."""
    if abs(x) >= _REDUCE_MAX:  # beyond the domain: modulo a period first (finite, not accurate)
        x = x % (4.0 * _PIO2_1)
    fn = _floor(x * _INVPIO2 + 0.5)
    r = x - fn * _PIO2_1
    w = fn * _PIO2_1T
    y0 = r - w
    j = _exponent(x)
    if j - _exponent(y0) > 16:  # cancellation: the next 33 bits of pi/2
        t = r
        w = fn * _PIO2_2
        r = t - w
        w = fn * _PIO2_2T - ((t - r) - w)
        y0 = r - w
        if j - _exponent(y0) > 49:  # and the last
            t = r
            w = fn * _PIO2_3
            r = t - w
            w = fn * _PIO2_3T - ((t - r) - w)
            y0 = r - w
    y1 = (r - y0) - w
    return int(fn - 4.0 * _floor(0.25 * fn)), y0, y1  # n mod 4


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
    q = n
    if q == 0:
        return _sin_kernel(y0, y1)
    if q == 1:
        return _cos_kernel(y0, y1)
    if q == 2:
        return -_sin_kernel(y0, y1)
    return -_cos_kernel(y0, y1)


@njit(cache=True)
def cos(x: float) -> float:
    """The cosine of x (radians)."""
    if x != x or abs(x) == _INF:
        return _NAN if x == x else x
    if abs(x) <= _PIO4:
        if abs(x) < 7.450580596923828e-09:
            return 1.0
        return _cos_kernel(x, 0.0)
    n, y0, y1 = _rem_pio2(x)
    q = n
    if q == 0:
        return _cos_kernel(y0, y1)
    if q == 1:
        return -_sin_kernel(y0, y1)
    if q == 2:
        return -_cos_kernel(y0, y1)
    return _sin_kernel(y0, y1)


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
    k = _exponent(y) - _exponent(x)
    if k > 60:  # |y/x| > 2^60
        z = _PI_O_2 + 0.5 * _PI_LO
        m &= 1
    elif x < 0.0 and k < -60:  # |y|/x < -2^-60
        z = 0.0
    else:
        z = atan(abs(y / x))
    if m == 0:
        return z
    if m == 1:
        return -z
    if m == 2:
        return _PI - (z - _PI_LO)
    return (z - _PI_LO) - _PI


# --- hypot ---------------------------------------------------------------------------------------
@njit(cache=True)
def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) without overflow or underflow on the way (both scaled by a power of two
    first)."""
    a, b = abs(x), abs(y)
    if a == _INF or b == _INF:
        return _INF
    if a != a or b != b:
        return _NAN
    if a < b:
        a, b = b, a
    if b == 0.0:
        return a
    e = _exponent(a)
    a = math.ldexp(a, -e)  # [0.5, 1)
    b = math.ldexp(b, -e)
    return _scale(math.sqrt(a * a + b * b), e)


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
    return _floor(y) == y


@njit(cache=True)
def _is_odd(y: float) -> bool:
    """Whether the integer y is odd (every double from 2^53 up is even)."""
    return abs(y) < 9007199254740992.0 and _floor(0.5 * y) != 0.5 * y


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
    k = _floor(t + 0.5)
    r = (t - k) + t_lo  # |r| <= 1/2 (t - k is exact)
    q, qe = _two_prod(r, _LN2_D_HI)
    qe += r * _LN2_D_LO
    v = exp(q)
    return _scale(v + v * qe, int(k))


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
