"""numpy's own float64 ``log``, ``exp``, ``log10``, ``arctan2`` and ``power``, callable from
compiled code, so that a compiled kernel rounds every transcendental as numpy does.

numba's ``math.log``, ``math.atan2``, ... are the C library's (through LLVM); numpy's are its
own SIMD loops (AVX-512 or SVML on this kind of machine), and the two differ in the last bit in
0.3-20 % of values. Every published run was made with numpy's, and the nodes use numpy's, so a
kernel that must give the very same numbers cannot use numba's. Instead it calls numpy's loop
itself: each ufunc keeps, for every type signature, a pointer to the inner loop that
``np.log(x)`` runs on this CPU (``PyUFuncObject.functions``, public C API, its layout unchanged
since numpy 1.x); this module finds the float64 one, registers it with LLVM under a fixed
symbol name (so compiled code that calls it can still be cached: the name, not the address,
is in the cache), and wraps it in compiled functions on arrays (``*_into``) and on numbers
(``*_one``). Same loop, same CPU dispatch, so the same bits as numpy for every value, on any
machine; :func:`_check` confirms it when the module is imported, and the tests confirm it on a
million values and the special ones.

The array functions take C-contiguous float64 arrays of equal size; the output may be an
input.
"""

from __future__ import annotations

import ctypes
import math
from typing import Any

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types
from numpy.typing import NDArray

from swarm_fusion.errors import SwarmError

__all__ = ['arctan2_into', 'atan2_one', 'exp_into', 'exp_one', 'log10_into', 'log10_one',
           'log_into', 'log_one', 'power_by_float_one', 'power_into', 'power_one']

# PyUFuncObject (numpy/ufuncobject.h): after PyObject_HEAD (16 bytes on a 64-bit CPython),
# int nin, nout, nargs, identity; then PyUFuncGenericFunction *functions; void **data;
# int ntypes, reserved1; const char *name; char *types.
_NIN, _FUNCTIONS, _DATA, _NTYPES, _NAME, _TYPES = 16, 32, 40, 48, 56, 64
_NPY_DOUBLE = 12


def _pointer_at(address: int) -> int:
    """The pointer stored at ``address`` (0 for NULL)."""
    return ctypes.c_void_p.from_address(address).value or 0


def _loop_of(ufunc: np.ufunc) -> int:
    """The address of ``ufunc``'s all-float64 inner loop, after checking that the object is
    laid out as expected (its name, counts and type codes read back as numpy reports them)."""
    base = id(ufunc)
    nin, nout, nargs = (ctypes.c_int * 3).from_address(base + _NIN)
    ntypes = ctypes.c_int.from_address(base + _NTYPES).value
    name = ctypes.c_char_p.from_address(base + _NAME).value
    if (name != ufunc.__name__.encode() or (nin, nout, nargs) != (ufunc.nin, ufunc.nout,
                                                                    ufunc.nargs)
            or ntypes != ufunc.ntypes):
        msg = (f'numpy {np.__version__}: np.{ufunc.__name__} is not laid out as numpy_math '
               'expects (PyUFuncObject); its loops cannot be called from compiled code')
        raise SwarmError(msg)
    codes = ctypes.string_at(_pointer_at(base + _TYPES), ntypes * nargs)
    want = bytes([_NPY_DOUBLE]) * nargs
    index = next((t for t in range(ntypes) if codes[t * nargs:(t + 1) * nargs] == want), None)
    if index is None or ufunc.types[index] != 'd' * ufunc.nin + '->d':
        msg = f'numpy {np.__version__}: np.{ufunc.__name__} has no float64 loop'
        raise SwarmError(msg)
    data = _pointer_at(base + _DATA)
    if data and _pointer_at(data + 8 * index):
        msg = f'numpy {np.__version__}: np.{ufunc.__name__} float64 loop needs data'
        raise SwarmError(msg)
    loop = _pointer_at(_pointer_at(base + _FUNCTIONS) + 8 * index)
    if not loop:
        msg = f'numpy {np.__version__}: np.{ufunc.__name__} float64 loop is NULL'
        raise SwarmError(msg)
    return loop


_UFUNCS = {'log': np.log, 'exp': np.exp, 'log10': np.log10, 'arctan2': np.arctan2,
           'power': np.power}
_ADDRESSES = {name: _loop_of(ufunc) for name, ufunc in _UFUNCS.items()}
for _name, _address in _ADDRESSES.items():
    llvm.add_symbol(f'swarm_numpy_math_{_name}', _address)

# The loop's C signature, void (char **args, npy_intp const *dimensions,
# npy_intp const *steps, void *data), with the pointers passed as integers (the same
# registers on every 64-bit ABI numba targets).
_SIG = types.void(types.intp, types.intp, types.intp, types.intp)
_log: Any = types.ExternalFunction('swarm_numpy_math_log', _SIG)
_exp: Any = types.ExternalFunction('swarm_numpy_math_exp', _SIG)
_log10: Any = types.ExternalFunction('swarm_numpy_math_log10', _SIG)
_arctan2: Any = types.ExternalFunction('swarm_numpy_math_arctan2', _SIG)
_power: Any = types.ExternalFunction('swarm_numpy_math_power', _SIG)


# A call's arguments in one small array: the data pointers, the length, the strides (8: each
# array contiguous). It is written to after the call, which keeps it alive until then.
@njit(cache=True)
def _unary_args(x: NDArray[np.float64], out: NDArray[np.float64]) -> NDArray[np.intp]:
    if x.size != out.size:
        raise ValueError('numpy_math: input and output sizes differ')
    a = np.empty(5, dtype=np.intp)
    a[0], a[1], a[2], a[3], a[4] = x.ctypes.data, out.ctypes.data, x.size, 8, 8
    return a


@njit(cache=True)
def _binary_args(x: NDArray[np.float64], y: NDArray[np.float64], out: NDArray[np.float64]
                 ) -> NDArray[np.intp]:
    if x.size != out.size or y.size != out.size:
        raise ValueError('numpy_math: input and output sizes differ')
    a = np.empty(7, dtype=np.intp)
    a[0], a[1], a[2], a[3] = x.ctypes.data, y.ctypes.data, out.ctypes.data, x.size
    a[4], a[5], a[6] = 8, 8, 8
    return a


@njit(cache=True)
def log_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = np.log(x)."""
    a = _unary_args(x, out)
    p = a.ctypes.data
    _log(p, p + 16, p + 24, 0)
    a[0] = 0


@njit(cache=True)
def exp_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = np.exp(x)."""
    a = _unary_args(x, out)
    p = a.ctypes.data
    _exp(p, p + 16, p + 24, 0)
    a[0] = 0


@njit(cache=True)
def log10_into(x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """out[:] = np.log10(x)."""
    a = _unary_args(x, out)
    p = a.ctypes.data
    _log10(p, p + 16, p + 24, 0)
    a[0] = 0


@njit(cache=True)
def arctan2_into(y: NDArray[np.float64], x: NDArray[np.float64], out: NDArray[np.float64]
                 ) -> None:
    """out[:] = np.arctan2(y, x)."""
    a = _binary_args(y, x, out)
    p = a.ctypes.data
    _arctan2(p, p + 24, p + 32, 0)
    a[0] = 0


@njit(cache=True)
def power_into(x: NDArray[np.float64], y: NDArray[np.float64], out: NDArray[np.float64]
               ) -> None:
    """out[:] = np.power(x, y) (the general loop: numpy's ``x ** 2.0`` and ``x ** 0.5`` on
    arrays take shortcuts, square and sqrt, that this does not)."""
    a = _binary_args(x, y, out)
    p = a.ctypes.data
    _power(p, p + 24, p + 32, 0)
    a[0] = 0


@njit(cache=True)
def log_one(x: float) -> float:
    """np.log(x) of one number."""
    v = np.empty(1)
    v[0] = x
    log_into(v, v)
    return float(v[0])


@njit(cache=True)
def exp_one(x: float) -> float:
    """np.exp(x) of one number."""
    v = np.empty(1)
    v[0] = x
    exp_into(v, v)
    return float(v[0])


@njit(cache=True)
def log10_one(x: float) -> float:
    """np.log10(x) of one number."""
    v = np.empty(1)
    v[0] = x
    log10_into(v, v)
    return float(v[0])


@njit(cache=True)
def atan2_one(y: float, x: float) -> float:
    """np.arctan2(y, x) of one pair."""
    v = np.empty(2)
    v[0], v[1] = y, x
    out = np.empty(1)
    arctan2_into(v[:1], v[1:], out)
    return float(out[0])


@njit(cache=True)
def power_one(x: float, y: float) -> float:
    """np.power(x, y) of one pair (the general loop)."""
    v = np.empty(2)
    v[0], v[1] = x, y
    out = np.empty(1)
    power_into(v[:1], v[1:], out)
    return float(out[0])


@njit(cache=True)
def power_by_float_one(x: float, exponent: float) -> float:
    """``x ** exponent`` as numpy computes it for an array ``x`` and a float exponent (one
    element of it): its shortcuts for 2, 0.5, -1, 1 and 0 (square, sqrt, reciprocal, copy,
    ones), else its power loop."""
    if exponent == 2.0:
        return x * x
    if exponent == 0.5:
        return math.sqrt(x)
    if exponent == -1.0:
        return 1.0 / x
    if exponent == 1.0:
        return x
    if exponent == 0.0:
        return 1.0
    return power_one(x, exponent)


def _check() -> None:
    """Each loop, called as the compiled functions call it (here through ctypes, which costs
    no compile), gives numpy's result on a spread of values and the special ones."""
    loop = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                            ctypes.c_void_p)
    values = np.concatenate([np.geomspace(1e-300, 1e300, 61), -np.geomspace(1e-5, 1e5, 11),
                             np.linspace(-40.0, 40.0, 97),
                             [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324]])
    other = np.roll(values, 7)
    for name, ufunc in _UFUNCS.items():
        ins = [values] if ufunc.nin == 1 else [values, other]
        out = np.empty_like(values)
        args = (ctypes.c_void_p * (len(ins) + 1))(*[a.ctypes.data for a in (*ins, out)])
        dims = (ctypes.c_ssize_t * 1)(len(values))
        steps = (ctypes.c_ssize_t * (len(ins) + 1))(*[8] * (len(ins) + 1))
        with np.errstate(all='ignore'):
            loop(_ADDRESSES[name])(args, dims, steps, None)
            want = ufunc(*ins)
        if not np.array_equal(out.view(np.int64), want.view(np.int64)):
            msg = (f'numpy {np.__version__}: the float64 loop found for np.{name} does not '
                   'give np.' + name + "'s results")
            raise SwarmError(msg)


_check()
