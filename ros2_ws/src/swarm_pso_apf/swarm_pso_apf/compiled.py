"""Compiled kernels on one core or on all of them: the same loops, the same numbers.

A kernel whose loop over the robots has independent iterations is written once with
``numba.prange`` and compiled twice (:func:`twins`): plainly (``prange`` is ``range``), and with
``parallel=True``, which spreads the robots over the machine's cores. Each robot's numbers do
not depend on which core computed them, so both give the same result bit for bit. The threads
cost a few microseconds a loop: only swarms of :data:`PARALLEL_MIN` robots or more use them
(:func:`parallel_for`: measured, 100 robots gain a little, 300 a fifth, 1,000 two fifths), and
never when numba is limited to one thread (the workers of a parallel batch are: each run on one
core, the runs side by side).
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
from numba import njit

__all__ = ['PARALLEL_MIN', 'parallel_for', 'twins']

F = TypeVar('F', bound=Callable[..., Any])

#: The smallest swarm whose kernels run on all cores.
PARALLEL_MIN = 100


def twins(fn: F) -> tuple[F, F]:
    """(serial, parallel) compilations of ``fn``, each cached under its own name."""
    par = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + '_parallel',
                             fn.__defaults__, fn.__closure__)
    par.__qualname__ = fn.__qualname__ + '_parallel'
    par.__doc__ = fn.__doc__
    return (cast(F, njit(cache=True)(fn)), cast(F, njit(cache=True, parallel=True)(par)))


def parallel_for(n: int) -> bool:
    """True when a swarm of ``n`` robots should use the parallel twins."""
    return n >= PARALLEL_MIN and numba.get_num_threads() > 1
