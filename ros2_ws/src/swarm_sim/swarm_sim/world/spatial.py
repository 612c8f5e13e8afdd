"""Which pairs of points are near each other: the spatial index behind every N-body check.

Robot-robot rays, contacts, the radio and the start placement each need "which robots are
within r of which", which is O(N^2) if every pair is tested. A grid of cells of side r (a
compiled loop) answers it in O(N log N + pairs); the exact test on those pairs stays with the
caller, so the results are the same as testing every pair, only cheaper. (It replaced a k-d tree,
``scipy.spatial.cKDTree``, whose per-query cost dominated small swarms; same pairs.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from swarm_pso_apf.geometry import hypot_against

__all__ = ['grouped_pairs', 'near_pairs', 'pairs_between', 'row_starts']

@njit(cache=True)
def _pairs_kernel(a: NDArray[np.float64], b: NDArray[np.float64], reach: float,
                  same: bool) -> NDArray[np.intp]:
    """Pairs (i, j) with |a[i] - b[j]| <= reach, sorted by i then j (``same``: a is b, and
    i == j is left out), from a grid of cells of side ``reach`` over b: each point of a tests
    the points of b in its own and the 8 surrounding cells. A point with a non-finite
    coordinate is near nothing."""
    n, m = len(a), len(b)
    out = np.empty((max(16, 4 * n), 2), dtype=np.intp)
    count = 0
    finite_b = np.empty(m, dtype=np.bool_)
    x0 = y0 = math.inf
    x1 = y1 = -math.inf
    for j in range(m):
        finite_b[j] = math.isfinite(b[j, 0]) and math.isfinite(b[j, 1])
        if finite_b[j]:
            x0, x1 = min(x0, b[j, 0]), max(x1, b[j, 0])
            y0, y1 = min(y0, b[j, 1]), max(y1, b[j, 1])
    if n == 0 or not x0 <= x1 or not reach >= 0:
        return out[:0]
    # Cells no smaller than the reach (one ring of neighbours covers it), and no more of them
    # than about 4 per point of b (a sparse swarm gets coarser cells, never a huge grid).
    side = max(reach, max(x1 - x0, y1 - y0) / (2.0 * math.sqrt(m) + 1.0), 1e-300)
    cols = int((x1 - x0) / side) + 1
    rows = int((y1 - y0) / side) + 1
    # Counting sort of b by cell: the points of cell c are order[start[c]:start[c + 1]].
    start = np.zeros(cols * rows + 1, dtype=np.intp)
    cell_of = np.empty(m, dtype=np.intp)
    for j in range(m):
        if finite_b[j]:
            cell_of[j] = int((b[j, 0] - x0) / side) * rows + int((b[j, 1] - y0) / side)
            start[cell_of[j] + 1] += 1
    for c in range(cols * rows):
        start[c + 1] += start[c]
    order = np.empty(m, dtype=np.intp)
    fill = start[:-1].copy()
    for j in range(m):
        if finite_b[j]:
            order[fill[cell_of[j]]] = j
            fill[cell_of[j]] += 1
    found = np.empty(m, dtype=np.intp)
    for i in range(n):
        if not (math.isfinite(a[i, 0]) and math.isfinite(a[i, 1])):
            continue
        ci = math.floor((a[i, 0] - x0) / side)
        cj = math.floor((a[i, 1] - y0) / side)
        k = 0
        for col in range(max(ci - 1, 0), min(ci + 1, cols - 1) + 1):
            for row in range(max(cj - 1, 0), min(cj + 1, rows - 1) + 1):
                c = col * rows + row
                for t in range(start[c], start[c + 1]):
                    j = order[t]
                    if (same and j == i) or hypot_against(a[i, 0] - b[j, 0],
                                                          a[i, 1] - b[j, 1], reach) > reach:
                        continue
                    # insertion: found[:k] stays sorted
                    p = k
                    while p > 0 and found[p - 1] > j:
                        found[p] = found[p - 1]
                        p -= 1
                    found[p] = j
                    k += 1
        if count + k > len(out):
            grown = np.empty((2 * (count + k), 2), dtype=np.intp)
            grown[:count] = out[:count]
            out = grown
        for p in range(k):
            out[count, 0], out[count, 1] = i, found[p]
            count += 1
    return out[:count]


@njit(cache=True)
def grouped_pairs(a: NDArray[np.float64], b: NDArray[np.float64], reach: float, same: bool,
                  a_start: NDArray[np.intp], b_start: NDArray[np.intp]) -> NDArray[np.intp]:
    """:func:`_pairs_kernel` within groups only: group g is ``a[a_start[g]:a_start[g + 1]]``
    against ``b[b_start[g]:b_start[g + 1]]`` (the runs packed into one world, which cannot see
    each other), indices into the whole arrays, sorted by i then j. One group: exactly
    ``_pairs_kernel(a, b, reach, same)``."""
    groups = len(a_start) - 1
    if groups == 1:
        return _pairs_kernel(a, b, reach, same)
    parts = []
    total = 0
    for g in range(groups):
        a0, a1, b0, b1 = a_start[g], a_start[g + 1], b_start[g], b_start[g + 1]
        part = _pairs_kernel(np.ascontiguousarray(a[a0:a1]), np.ascontiguousarray(b[b0:b1]),
                             reach, same)
        for p in range(len(part)):
            part[p, 0] += a0
            part[p, 1] += b0
        parts.append(part)
        total += len(part)
    out = np.empty((total, 2), dtype=np.intp)
    k = 0
    for part in parts:
        out[k:k + len(part)] = part
        k += len(part)
    return out


def near_pairs(points: NDArray[np.float64], reach: float) -> NDArray[np.intp]:
    """Ordered pairs (P, 2) of distinct indices (i, j), both directions, with
    ``|points[i] - points[j]| <= reach``; sorted by i, then j. Non-finite points pair with none.

    Args:
        points: (N, 2) positions (m).
        reach: the largest distance that counts (m); a superset margin is the caller's choice.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    return _pairs_kernel(pts, pts, float(reach), True)


def pairs_between(a: NDArray[np.float64], b: NDArray[np.float64], reach: float
                  ) -> NDArray[np.intp]:
    """Pairs (P, 2) (i, j) with ``|a[i] - b[j]| <= reach`` (zero distance included); sorted by
    i, then j. Points with a non-finite coordinate are near nothing."""
    return _pairs_kernel(np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 2),
                         np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 2),
                         float(reach), False)


def row_starts(rows: NDArray[np.intp], n: int) -> NDArray[np.intp]:
    """(n + 1,) where each row's entries begin in ``rows`` sorted ascending (the first column
    of sorted pairs): row i owns ``[starts[i], starts[i + 1])``."""
    return np.searchsorted(rows, np.arange(n + 1)).astype(np.intp)
