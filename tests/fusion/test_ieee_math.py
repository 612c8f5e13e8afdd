"""The project's elementary functions (swarm_fusion.ieee_math): the compiled kernels give the
bits of a pure-Python evaluation of the same algorithm (Python floats are IEEE doubles on
every machine: so does every CPU) on 100,000 inputs each, edge cases included; they are within
the documented ulps of mpmath's value at 120 bits; and C99's special values hold."""

from __future__ import annotations

import math
import random
import struct
import types
from collections.abc import Callable
from pathlib import Path

import mpmath
import numpy as np
import pytest
from swarm_fusion import ieee_arrays, ieee_math

N = 100_000
#: The documented accuracy (ieee_math's docstring), in ulps of the exact result.
BOUND = {'exp': 1.0, 'log': 1.0, 'log10': 1.5, 'log1p': 3.0, 'expm1': 3.0, 'pow': 2.0,
         'atan2': 1.5, 'sin': 1.0, 'cos': 1.0, 'hypot': 1.5}
REFERENCE: dict[str, Callable[..., object]] = {
    'exp': mpmath.exp, 'log': mpmath.log, 'log10': mpmath.log10, 'log1p': mpmath.log1p,
    'expm1': mpmath.expm1, 'pow': mpmath.power, 'atan2': mpmath.atan2, 'sin': mpmath.sin,
    'cos': mpmath.cos, 'hypot': mpmath.hypot}
TINY = 5e-324
EDGES = [0.0, -0.0, TINY, -TINY, 2.2250738585072014e-308, 1e-310, -1e-310, 1e-300, 0.5, 1.0,
         -1.0, 2.0, 1e300, -1e300, 1.7976931348623157e308, -1.7976931348623157e308, math.inf,
         -math.inf, math.nan, math.pi, -math.pi, math.pi / 2, 709.78, -745.1, 1e6, 3e7]


def _pure_python() -> types.ModuleType:
    """ieee_math's sources (ieee_ops, ieee_trig, ieee_math) with njit taken away and their
    imports of each other dropped, in one module: the same algorithm on Python floats."""
    module = types.ModuleType('ieee_math_python')
    folder = Path(ieee_math.__file__).parent
    for name in ('ieee_ops', 'ieee_trig', 'ieee_math'):
        lines = [line for line in (folder / f'{name}.py').read_text().splitlines()
                 if not line.startswith('from swarm_fusion.ieee_')]
        source = '\n'.join(lines).replace(
            'from numba import njit', 'def njit(*args, **kwargs):\n    return lambda f: f')
        exec(compile(source, f'{name}_python', 'exec'), module.__dict__)
    return module


def _log_uniform(r: random.Random, low: float, high: float) -> float:
    return math.exp(r.uniform(math.log(low), math.log(high)))


def _inputs(name: str) -> list[tuple[float, ...]]:
    """N inputs of the function, the same every run: its domain across every magnitude, and
    the edge cases."""
    r = random.Random(name)

    def signed(low: float, high: float) -> float:
        return r.choice((-1.0, 1.0)) * _log_uniform(r, low, high)

    one: dict[str, Callable[[], float]] = {
        'exp': lambda: r.uniform(-746.0, 710.0) if r.random() < 0.8 else signed(1e-300, 1.0),
        'log': lambda: _log_uniform(r, 1e-323, 1e308),
        'log10': lambda: _log_uniform(r, 1e-323, 1e308),
        'log1p': lambda: signed(1e-300, 0.999) if r.random() < 0.5
        else _log_uniform(r, 1e-3, 1e300),
        'expm1': lambda: r.uniform(-50.0, 709.0) if r.random() < 0.5 else signed(1e-300, 1.0),
        'sin': lambda: r.uniform(-10.0, 10.0) if r.random() < 0.5 else r.uniform(-1.6e6, 1.6e6),
        'cos': lambda: r.uniform(-10.0, 10.0) if r.random() < 0.5 else r.uniform(-1.6e6, 1.6e6),
    }
    if name in one:
        return [(x,) for x in EDGES] + [(one[name](),) for _ in range(N)]
    pairs = [(a, b) for a in EDGES for b in EDGES]
    while len(pairs) < N + len(EDGES) ** 2:
        if name == 'pow':
            x, y = _log_uniform(r, 1e-10, 1e10), r.uniform(-60.0, 60.0)
            if r.random() < 0.1:
                x, y = -x, float(round(y))  # a negative base, an integer exponent
            if abs(y * math.log2(abs(x))) < 1000.0:
                pairs.append((x, y))
        else:
            pairs.append((signed(1e-300, 1e300), signed(1e-300, 1e300)))
    return pairs


def _bits(v: float) -> bytes:
    return struct.pack('<d', v)


@pytest.fixture(scope='module')
def python() -> types.ModuleType:
    return _pure_python()


@pytest.mark.parametrize('name', sorted(BOUND))
def test_compiled_bits_equal_the_pure_python_bits(python: types.ModuleType, name: str) -> None:
    compiled, plain = getattr(ieee_math, name), getattr(python, name)
    differ = [a for a in _inputs(name) if _bits(compiled(*a)) != _bits(plain(*a))]
    assert not differ, f'{len(differ)} inputs differ, e.g. {differ[:3]}'


def _ulps(value: float, exact: mpmath.mpf) -> float:
    """The error of value in ulps of the exact result (the subnormal spacing at the least)."""
    if exact == 0:
        return float(abs(mpmath.mpf(value)) / mpmath.mpf(2) ** -1074)
    _, exponent = mpmath.frexp(exact)
    return float(abs(mpmath.mpf(value) - exact) / mpmath.mpf(2) ** max(exponent - 53, -1074))


def worst_ulps(name: str) -> tuple[float, tuple[float, ...] | None]:
    """The largest error (ulps, against mpmath at 120 bits) over the test's inputs of the
    function's documented domain, and where it is."""
    mpmath.mp.prec = 120
    f, reference = getattr(ieee_math, name), REFERENCE[name]
    worst, at = 0.0, None
    for a in _inputs(name):
        v = f(*a)
        if not math.isfinite(v) or not all(math.isfinite(x) and x != 0.0 for x in a):
            continue  # the special values (mpmath has no signed zero): below
        if name in ('sin', 'cos') and abs(a[0]) > 1.6e6:
            continue  # beyond the documented domain
        if name == 'pow' and (a[0] <= 0.0 or abs(a[1] * math.log2(a[0])) >= 1000.0) \
                and not (a[0] < 0.0 and a[1] == math.floor(a[1])):
            continue
        exact = reference(*(mpmath.mpf(x) for x in a))
        if isinstance(exact, mpmath.mpc) or abs(exact) > mpmath.mpf('1.7976931348623157e308'):
            continue
        e = _ulps(v, exact)
        if e > worst:
            worst, at = e, a
    return worst, at


@pytest.mark.parametrize('name', sorted(BOUND))
def test_within_the_documented_ulps_of_mpmath(name: str) -> None:
    worst, at = worst_ulps(name)
    assert worst < BOUND[name], f'{name}{at}: {worst:.3f} ulps'


nan, inf, pi = math.nan, math.inf, math.pi


@pytest.mark.parametrize(('call', 'expected'), [
    (lambda m: m.exp(-inf), 0.0), (lambda m: m.exp(inf), inf), (lambda m: m.exp(0.0), 1.0),
    (lambda m: m.exp(1000.0), inf), (lambda m: m.exp(-1000.0), 0.0),
    (lambda m: m.log(0.0), -inf), (lambda m: m.log(-0.0), -inf), (lambda m: m.log(1.0), 0.0),
    (lambda m: m.log(inf), inf), (lambda m: m.log10(1000.0), 3.0),
    (lambda m: m.log10(1e-300), -300.0), (lambda m: m.log1p(-1.0), -inf),
    (lambda m: m.log1p(-0.0), -0.0), (lambda m: m.expm1(-inf), -1.0),
    (lambda m: m.expm1(-0.0), -0.0), (lambda m: m.sin(-0.0), -0.0), (lambda m: m.cos(0.0), 1.0),
    (lambda m: m.atan2(0.0, -0.0), pi), (lambda m: m.atan2(-0.0, -0.0), -pi),
    (lambda m: m.atan2(-0.0, 0.0), -0.0), (lambda m: m.atan2(1.0, 0.0), pi / 2),
    (lambda m: m.atan2(inf, -inf), 3 * pi / 4), (lambda m: m.atan2(-1.0, -inf), -pi),
    (lambda m: m.atan2(1.0, 1.0), pi / 4), (lambda m: m.hypot(3.0, 4.0), 5.0),
    (lambda m: m.hypot(inf, nan), inf), (lambda m: m.hypot(-nan, -inf), inf),
    (lambda m: m.hypot(1e308, 1e308), 1.4142135623730951e308),
    (lambda m: m.pow(nan, 0.0), 1.0), (lambda m: m.pow(1.0, nan), 1.0),
    (lambda m: m.pow(-1.0, inf), 1.0), (lambda m: m.pow(0.5, -inf), inf),
    (lambda m: m.pow(-0.0, -3.0), -inf), (lambda m: m.pow(-0.0, -2.0), inf),
    (lambda m: m.pow(-0.0, 3.0), -0.0), (lambda m: m.pow(-inf, 3.0), -inf),
    (lambda m: m.pow(-inf, -3.0), -0.0), (lambda m: m.pow(-8.0, 1.0 / 3.0), nan),
    (lambda m: m.pow(-2.0, 3.0), -8.0), (lambda m: m.pow(2.0, 10.0), 1024.0),
    (lambda m: m.pow(10.0, -3.0), 0.001), (lambda m: m.pow(2.0, -1074.0), TINY),
    (lambda m: m.pow(2.0, 1024.0), inf), (lambda m: m.pow(4.0, 0.5), 2.0),
])
def test_special_values_by_hand(call: Callable[[types.ModuleType], float],
                                expected: float) -> None:
    got = call(ieee_math)
    if math.isnan(expected):
        assert math.isnan(got)
    else:
        assert _bits(got) == _bits(expected), (got, expected)


def test_nan_in_nan_out() -> None:
    for name in ('exp', 'log', 'log10', 'log1p', 'expm1', 'sin', 'cos'):
        assert math.isnan(getattr(ieee_math, name)(nan)), name
    for name in ('atan2', 'hypot', 'pow'):
        assert math.isnan(getattr(ieee_math, name)(nan, 0.5)), name


def test_the_array_forms_give_the_scalar_bits() -> None:
    r = random.Random(11)
    xs = [r.uniform(-20.0, 20.0) for _ in range(200)] + [0.0, -0.0, inf, -inf, nan]
    a = np.array(xs).reshape(5, 41)
    for name in ('exp', 'expm1', 'sin', 'cos'):
        got = getattr(ieee_arrays, name)(a)
        assert got.shape == a.shape
        assert [_bits(v) for v in got.ravel()] == \
            [_bits(getattr(ieee_math, name)(x)) for x in xs], name
    positive = np.abs(a) + 1e-3
    for name in ('log', 'log10'):
        got = getattr(ieee_arrays, name)(positive)
        assert [_bits(v) for v in got.ravel()] == \
            [_bits(getattr(ieee_math, name)(float(x))) for x in positive.ravel()], name
    # The binary ones broadcast as numpy does: a row against every row, a scalar against all.
    row = np.array(xs[:41])
    for name, fn in (('atan2', ieee_math.atan2), ('hypot', ieee_math.hypot)):
        got = getattr(ieee_arrays, name)(a, row)
        assert got.shape == a.shape
        assert [_bits(v) for v in got.ravel()] == \
            [_bits(fn(float(x), float(y))) for x, y in zip(a.ravel(), np.tile(row, 5),
                                                           strict=True)], name
    got = ieee_arrays.power(10.0, a)
    assert [_bits(v) for v in got.ravel()] == [_bits(ieee_math.pow(10.0, x)) for x in xs]
    # power's exact shortcuts: a square, a square root and a reciprocal as IEEE rounds them.
    for exponent, want in ((2.0, positive * positive), (0.5, np.sqrt(positive)),
                           (-1.0, 1.0 / positive)):
        assert np.array_equal(ieee_arrays.power(positive, exponent), want, equal_nan=True)


def test_the_array_kernels_check_their_sizes() -> None:
    with pytest.raises(ValueError, match='sizes differ'):
        ieee_arrays.exp_into(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match='sizes differ'):
        ieee_arrays.atan2_into(np.zeros(4), np.zeros(3), np.zeros(4))


if __name__ == '__main__':  # the measured column of docs/reproducibility.md
    for function in BOUND:
        error, where = worst_ulps(function)
        print(f'{function:6s} {error:.2f} ulps (documented < {BOUND[function]}) at {where}')
