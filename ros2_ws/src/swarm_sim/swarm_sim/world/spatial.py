"""Which pairs of points are near each other: the spatial index behind every N-body check.

Robot-robot rays, contacts, the radio and the start placement each need "which robots are
within r of which", which is O(N^2) if every pair is tested. A k-d tree (``scipy.spatial``)
answers it in O(N log N + pairs); the exact test on those pairs stays with the caller, so the
results are the same as testing every pair, only cheaper.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ['near_pairs', 'pairs_between', 'row_starts']

_NO_PAIRS = np.zeros((0, 2), dtype=np.intp)


def near_pairs(points: NDArray[np.float64], reach: float) -> NDArray[np.intp]:
    """Ordered pairs (P, 2) of distinct indices (i, j), both directions, with
    ``|points[i] - points[j]| <= reach``; sorted by i, then j. Non-finite points pair with none.

    Args:
        points: (N, 2) positions (m).
        reach: the largest distance that counts (m); a superset margin is the caller's choice.
    """
    keep = _finite(points)
    if len(keep) < 2 or not reach >= 0:
        return _NO_PAIRS
    half = cKDTree(points[keep]).query_pairs(reach, output_type='ndarray')
    if len(half) == 0:
        return _NO_PAIRS
    half = keep[half]
    both = np.concatenate([half, half[:, ::-1]]).astype(np.intp)
    return both[np.argsort(both[:, 0] * len(points) + both[:, 1], kind='stable')]


def pairs_between(a: NDArray[np.float64], b: NDArray[np.float64], reach: float
                  ) -> NDArray[np.intp]:
    """Pairs (P, 2) (i, j) with ``|a[i] - b[j]| <= reach`` (zero distance included); sorted by
    i, then j. Points with a non-finite coordinate are near nothing."""
    ia, ib = _finite(a), _finite(b)
    if len(ia) == 0 or len(ib) == 0 or not reach >= 0:
        return _NO_PAIRS
    hits = cKDTree(a[ia]).sparse_distance_matrix(cKDTree(b[ib]), reach, output_type='ndarray')
    both = np.stack([ia[hits['i']], ib[hits['j']]], axis=-1).astype(np.intp)
    return both[np.argsort(both[:, 0] * len(b) + both[:, 1], kind='stable')]


def _finite(points: NDArray[np.float64]) -> NDArray[np.intp]:
    if len(points) == 0:
        return np.zeros(0, np.intp)
    return np.flatnonzero(np.isfinite(points).all(axis=-1))


def row_starts(rows: NDArray[np.intp], n: int) -> NDArray[np.intp]:
    """(n + 1,) where each row's entries begin in ``rows`` sorted ascending (the first column
    of sorted pairs): row i owns ``[starts[i], starts[i + 1])``."""
    return np.searchsorted(rows, np.arange(n + 1)).astype(np.intp)
