"""The sparse linear systems of the roadway fields, solved the same to the last bit on every
machine.

scipy's ``spsolve`` (SuperLU) hands its dense blocks to BLAS, whose kernels are picked by CPU
(OpenBLAS: Haswell, SkylakeX, ... on x86-64, others on aarch64) and round differently: the
ventilation and the gas field of one mine then differed in their last bits from one CPU to
another, and a run's chaos grew that into another outcome. Here the system is renumbered by
reverse Cuthill-McKee (a graph algorithm on integers), which gives the roadways' grids a narrow
band (some 10 to 120 cells wide), then factored as a band by Gaussian elimination without
pivoting, written out in plain compiled loops (no BLAS, no fused multiply-add): n b^2
operations for n unknowns and a half-band b, 0.05 to 0.5 s on the mines of the suite.

Without pivoting it is stable for the matrices the fields make: the ventilation's is the
graph Laplacian with fixed intakes and returns (symmetric, positive definite), the gas's an
M-matrix whose columns are diagonally dominant (the fluxes conserve mass). A zero pivot (a
singular system) raises.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import sparse
from scipy.sparse import csgraph

from swarm_sim.errors import SimError

__all__ = ['band_solve']


def band_solve(a: sparse.spmatrix | sparse.sparray, rhs: NDArray[np.float64]
               ) -> NDArray[np.float64]:
    """x with a x = rhs, for a square sparse ``a`` of symmetric structure (as the fields'
    stencils give) that needs no pivoting; raises SimError on a zero pivot."""
    csr = sparse.csr_matrix(a, dtype=np.float64)
    n = csr.shape[0]
    if csr.shape != (n, n) or len(rhs) != n:
        msg = f'band_solve: a {csr.shape} system with {len(rhs)} right-hand sides'
        raise SimError(msg)
    if n == 0:
        return np.zeros(0)
    csr.sum_duplicates()
    order = csgraph.reverse_cuthill_mckee(csr, symmetric_mode=False).astype(np.int64)
    where = np.empty(n, dtype=np.int64)
    where[order] = np.arange(n)
    coo = csr.tocoo()
    rows, cols = where[coo.row], where[coo.col]
    lower = int(max(0, np.max(rows - cols)))
    upper = int(max(0, np.max(cols - rows)))
    b = np.asarray(rhs, dtype=np.float64)[order]
    x, pivot = _solve_kernel(n, lower, upper, rows.astype(np.int64), cols.astype(np.int64),
                             np.ascontiguousarray(coo.data), np.ascontiguousarray(b))
    if pivot >= 0:
        msg = f'band_solve: the system is singular (zero pivot at unknown {int(order[pivot])})'
        raise SimError(msg)
    out = np.empty(n)
    out[order] = x
    return out


@njit(cache=True)
def _solve_kernel(n: int, lower: int, upper: int, rows: NDArray[np.int64],
                  cols: NDArray[np.int64], vals: NDArray[np.float64], b: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], int]:
    """Band LU without pivoting, then the two substitutions; (x, -1), or (_, k) when the k-th
    pivot is zero. Row i of the band holds columns i - lower .. i + upper."""
    width = lower + upper + 1
    band = np.zeros((n, width))
    for k in range(len(vals)):
        band[rows[k], cols[k] - rows[k] + lower] += vals[k]
    for k in range(n):
        pivot = band[k, lower]
        if pivot == 0.0 or pivot != pivot:
            return b, k
        last = min(n - 1, k + upper)
        for i in range(k + 1, min(n - 1, k + lower) + 1):
            below = band[i, k - i + lower]
            if below == 0.0:
                continue
            factor = below / pivot
            band[i, k - i + lower] = factor
            for j in range(k + 1, last + 1):
                band[i, j - i + lower] -= factor * band[k, j - k + lower]
    y = b.copy()
    for i in range(n):
        s = y[i]
        for j in range(max(0, i - lower), i):
            s -= band[i, j - i + lower] * y[j]
        y[i] = s
    for i in range(n - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, min(n - 1, i + upper) + 1):
            s -= band[i, j - i + lower] * y[j]
        y[i] = s / band[i, lower]
    return y, -1
