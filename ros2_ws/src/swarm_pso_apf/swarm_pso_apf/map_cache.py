"""What a process makes of a map, made once: the robots of a composed graph, or the runs of a
batch, on one map share their planning grids, search workspaces and wall field.

Keyed by the map's free cells (their bytes' digest), shape and the parameters it was made
with; the last few of each kind are kept. What is kept is read-only, or (the searches'
workspaces) left as new after every use; compiled kernels hold the interpreter lock, so that
two nodes of one process never use a workspace at once.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Hashable
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = ['KEPT', 'map_cached']

T = TypeVar('T')

#: Maps kept per kind.
KEPT = 4

_MADE: dict[str, dict[tuple[Hashable, ...], object]] = {}


def map_cached(kind: str, free: NDArray[np.bool_], params: tuple[Hashable, ...],
               make: Callable[[], T]) -> T:
    """``make()``, or what it made before for the same ``kind``, cells and ``params``."""
    cells = np.ascontiguousarray(free, dtype=bool)
    key = (hashlib.sha256(cells.tobytes()).hexdigest(), cells.shape, *params)
    made = _MADE.setdefault(kind, {})
    if key not in made:
        while len(made) >= KEPT:
            del made[next(iter(made))]
        made[key] = make()
    return made[key]  # type: ignore[return-value]
