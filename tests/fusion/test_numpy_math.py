"""numpy's own float64 loops called from compiled code (swarm_fusion.numpy_math), and the
compiled fusion pass that uses them, give numpy's numbers bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from swarm_fusion import numpy_math as nm
from swarm_fusion.fitness import bound_of as _bound
from swarm_fusion.fusion import (
    FusionParams,
    event_code,
    fusion,
    initial_memory,
    normalise,
    sense,
    update_personal_best,
    weights,
)

SPECIAL = np.array([0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 10.0, 1e-308, 5e-324, 1e308, np.inf, -np.inf,
                    np.nan, math.pi, -math.pi, 709.78, -745.2])


def _values(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.random(n) * 20.0, rng.normal(size=n) * 50.0,
                        10.0 ** rng.uniform(-300, 300, n), SPECIAL])
    return x, rng.permutation(np.concatenate([rng.normal(size=3 * n) * 3.0, SPECIAL]))


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(np.asarray(a).view(np.int64), np.asarray(b).view(np.int64)))


@pytest.mark.parametrize(('into', 'ufunc'), [(nm.log_into, np.log), (nm.exp_into, np.exp),
                                             (nm.log10_into, np.log10)])
def test_unary_loops_give_numpys_bits(into, ufunc) -> None:
    x, _ = _values(200_000, 1)
    out = np.empty_like(x)
    with np.errstate(all='ignore'):
        into(x, out)
        assert _same(out, ufunc(x))
        into(x, x)  # in place
        assert _same(x, out)


@pytest.mark.parametrize(('into', 'ufunc'), [(nm.arctan2_into, np.arctan2),
                                             (nm.power_into, np.power)])
def test_binary_loops_give_numpys_bits(into, ufunc) -> None:
    x, y = _values(200_000, 2)
    out = np.empty_like(x)
    with np.errstate(all='ignore'):
        into(x, y, out)
        assert _same(out, ufunc(x, y))


def test_one_number_functions_equal_the_array_ones() -> None:
    x, y = _values(500, 3)
    with np.errstate(all='ignore'):
        for v, w in zip(x, y, strict=True):
            assert _same(np.array([nm.log_one(v), nm.exp_one(v), nm.log10_one(v),
                                   nm.atan2_one(v, w), nm.power_one(v, w)]),
                         np.array([np.log(v), np.exp(v), np.log10(v), np.arctan2(v, w),
                                   np.power(v, w)]))


def test_a_short_array_and_a_slice_of_a_long_one_agree() -> None:
    # numpy's SIMD loops treat a tail of fewer than a vector's lanes on its own: every length
    # from 1 to 17 must still give the long array's numbers.
    x, _ = _values(40, 4)
    x = np.abs(x[:17]) + 0.1
    whole = np.log(x)
    for k in range(1, 18):
        out = np.empty(k)
        nm.log_into(np.ascontiguousarray(x[:k]), out)
        assert _same(out, whole[:k])


def test_mismatched_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match='sizes differ'):
        nm.log_into(np.ones(3), np.empty(2))


@njit(cache=True)
def _compiled_caller(x: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    nm.exp_into(x, out)
    return out


def test_a_compiled_caller_gets_numpys_bits() -> None:
    x, _ = _values(1000, 5)
    with np.errstate(all='ignore'):
        assert _same(_compiled_caller(x), np.exp(x))


@pytest.mark.parametrize('exponent', [2.0, 0.5, -1.0, 1.0, 0.0, 3.0, 1.0 / 3.0, -2.5])
def test_power_of_an_array_by_a_float_as_numpy(exponent: float) -> None:
    x, _ = _values(20_000, 6)
    with np.errstate(all='ignore'):
        want = x ** exponent
        got = np.array([nm.power_by_float_one(v, exponent) for v in x])
    assert _same(got, want)


def _sense_by_numpy(memory, readings, positions, fresh, p):
    """Algorithm 1 lines 12-20 composed of the module's numpy functions (the formulation the
    compiled pass replaced)."""
    detected, v = normalise(readings, p)
    code, f = event_code(detected), fusion(v, weights(p))
    if not all(p.signals_used):
        detected = v > 0
        code = event_code(detected & np.asarray(p.signals_used))
    code = np.where(fresh, code, memory.code).astype(np.uint8)
    v = np.where(fresh[:, None], v, memory.normalised)
    f = np.where(fresh, f, memory.fusion)
    pos = np.where(fresh[:, None], positions[:, :2], memory.position)
    decay = np.where(fresh, p.best_decay, 1.0)
    pb, pbf, _ = update_personal_best(memory.personal_best, memory.personal_best_fusion * decay,
                                      pos, np.where(fresh, f, -np.inf), code)
    with np.errstate(all='ignore'):
        bound = np.where(fresh, _bound(readings, detected, p), np.inf)
    return (code, v, f, pos, pb, pbf, memory.neighbourhood.fusion * decay, bound,
            np.where(fresh, readings[:, 0], np.nan), fresh & ((code != 0) | p.broadcast_always))


@pytest.mark.parametrize('params', [
    FusionParams(),
    FusionParams(signals_used=(True, False, False), best_decay=0.9),
    FusionParams(signals_used=(False, True, True), broadcast_always=True, call_decay=1.7),
])
def test_the_compiled_sense_equals_the_numpy_formulation(params: FusionParams) -> None:
    rng = np.random.default_rng(7)
    n = 400
    th = np.asarray(params.thresholds)
    readings = np.stack([th[0] * rng.uniform(0.0, 3.0, n), th[1] + rng.normal(0, 15, n),
                         th[2] * rng.uniform(0.0, 3.0, n)], axis=1)
    readings[::7, 1] = -np.inf  # no RF burst
    readings[::11, 2] = np.nan
    readings[::13] = th  # exactly at the thresholds
    positions = rng.uniform(-50, 50, (n, 3))
    memory = initial_memory(rng.uniform(-50, 50, (n, 3)))
    for _ in range(3):
        fresh = rng.random(n) < 0.7
        with np.errstate(all='ignore'):
            want = _sense_by_numpy(memory, readings, positions, fresh, params)
        memory, broadcast = sense(memory, readings, positions, fresh, params)
        got = (memory.code, memory.normalised, memory.fusion, memory.position,
               memory.personal_best, memory.personal_best_fusion, memory.neighbourhood.fusion,
               memory.bound, memory.gas, broadcast)
        for name, g, w in zip(('code', 'V', 'fusion', 'position', 'personal best',
                               'its fusion', 'neighbourhood fusion', 'bound', 'gas',
                               'broadcast'), got, want, strict=True):
            assert g.dtype == np.asarray(w).dtype, name
            assert np.array_equal(g, w, equal_nan=g.dtype.kind == 'f'), name
        readings = readings * rng.uniform(0.9, 1.3, readings.shape)
