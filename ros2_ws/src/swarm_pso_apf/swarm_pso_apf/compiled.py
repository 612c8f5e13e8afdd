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

__all__ = ['MOTION_FACTOR', 'PARALLEL_DRAWS', 'PARALLEL_MIN', 'parallel_for', 'twins']

F = TypeVar('F', bound=Callable[..., Any])

# numba's threading layer loaded now, before any kernel that calls a parallel twin is: such a
# kernel, loaded from the cache in a process that had not loaded the layer (no parallel twin
# called from Python yet, and parallel_for never asked numba for its threads), calls a null
# function, even on its serial branch (found: keyed_random.normal of three robots as the
# first thing a process computes died of a segmentation fault).
numba.get_num_threads()

#: The smallest swarm whose kernels run on all cores.
PARALLEL_MIN = 100

#: When robots can touch each other, the motion's substep loop starts its threads three times
#: a substep (each robot's step, the contacts, the commit), about fifty times a control step:
#: it takes its parallel twin only from this many times :data:`PARALLEL_MIN` robots
#: (measured on two cores: 100 robots 2.5x slower on both than on one, 300 even, 1,000 1.35x
#: faster).
MOTION_FACTOR = 5


#: A kernel of keyed draws (:mod:`swarm_pso_apf.keyed_random`) takes its parallel twins only for
#: this many draws or more, whatever its caller's swarm: a draw costs tens of nanoseconds, the
#: threads microseconds (measured on two cores: 200 normal draws 1.3x slower on both than on
#: one, 600 1.1x faster).
PARALLEL_DRAWS = 500


def twins(fn: F) -> tuple[F, F]:
    """(serial, parallel) compilations of ``fn``, each cached under its own name."""
    par = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + '_parallel',
                             fn.__defaults__, fn.__closure__)
    par.__qualname__ = fn.__qualname__ + '_parallel'
    par.__doc__ = fn.__doc__
    return (cast(F, njit(cache=True)(fn)), cast(F, njit(cache=True, parallel=True)(par)))


def parallel_for(n: int, factor: int = 1) -> bool:
    """True when a swarm of ``n`` robots should use the parallel twins (of a kernel whose
    threads pay off only from ``factor`` times :data:`PARALLEL_MIN` robots)."""
    return n >= PARALLEL_MIN * factor and numba.get_num_threads() > 1
