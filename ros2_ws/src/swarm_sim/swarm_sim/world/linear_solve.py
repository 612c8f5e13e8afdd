"""The sparse linear systems of the roadway fields, solved the same to the last bit on every
machine.

scipy's ``spsolve`` (SuperLU) hands its dense blocks to BLAS, whose kernels are picked by CPU
(OpenBLAS: Haswell, SkylakeX, ... on x86-64, others on aarch64) and round differently: the
ventilation and the gas field of one mine then differed in their last bits from one CPU to
another, and a run's chaos grew that into another outcome. Here every operation is plain
compiled arithmetic in a fixed order (no BLAS, no fused multiply-add), after the unknowns are
renumbered by reverse Cuthill-McKee (a graph algorithm on integers), which gives the roadways'
grids a narrow band. :func:`solve` then takes one of two ways, chosen by the system's size
alone (so the same on every machine):

* **band LU** (:func:`band_solve`): Gaussian elimination of the band without pivoting, exact
  to rounding; n b^2 operations and n (2b + 1) doubles for n unknowns and a half-band b, so
  for the mines of the suite (up to some 30,000 cells, b up to about 120: 0.2-0.5 s).
* **preconditioned Krylov iterations** (:func:`iterative_solve`) beyond that (a district of a
  million cells has a band of a thousand): conjugate gradients for a symmetric matrix (the
  ventilation's), BiCGSTAB otherwise (the gas's), each preconditioned by the matrix's ILU(0),
  the residual brought below 1e-12 of the right-hand side's norm; raises if it does not get
  there.

Without pivoting both are stable for the matrices the fields make: the ventilation's is the
graph Laplacian with fixed intakes and returns (symmetric, positive definite), the gas's an
M-matrix whose columns are diagonally dominant (the fluxes conserve mass). A zero pivot (a
singular system) raises.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import sparse
from scipy.sparse import csgraph

from swarm_sim.errors import SimError

__all__ = ['band_solve', 'iterative_solve', 'solve']

#: The largest band LU :func:`solve` takes: n b^2 multiply-adds and n (2b + 1) doubles.
BAND_WORK, BAND_CELLS = 2e9, 64_000_000
#: The iterative solver's goal (residual norm / right-hand side norm) and its step limit.
TOLERANCE, MAX_ITERATIONS = 1e-12, 20_000
#: The share of the dropped fill the preconditioner keeps on the diagonal (modified ILU:
#: row sums kept, which takes the grid Laplacian's condition from h^-2 to about h^-1).
MODIFIED = 0.97


def _renumbered(a: sparse.spmatrix | sparse.sparray, rhs: NDArray[np.float64], what: str
                ) -> tuple[sparse.csr_matrix, NDArray[np.int64], NDArray[np.float64]]:
    """(the matrix renumbered by reverse Cuthill-McKee, in CSR with sorted columns and no
    duplicates; the order, new -> old; the right-hand side renumbered)."""
    csr = sparse.csr_matrix(a, dtype=np.float64)
    n = csr.shape[0]
    if csr.shape != (n, n) or len(rhs) != n:
        msg = f'{what}: a {csr.shape} system with {len(rhs)} right-hand sides'
        raise SimError(msg)
    csr.sum_duplicates()
    order = csgraph.reverse_cuthill_mckee(csr, symmetric_mode=False).astype(np.int64)
    permuted = sparse.csr_matrix(csr[order][:, order])
    permuted.sum_duplicates()
    permuted.sort_indices()
    return permuted, order, np.ascontiguousarray(np.asarray(rhs, dtype=np.float64)[order])


def _half_bands(csr: sparse.csr_matrix) -> tuple[int, int]:
    coo = csr.tocoo()
    if coo.nnz == 0:
        return 0, 0
    d = coo.row.astype(np.int64) - coo.col.astype(np.int64)
    return int(max(0, d.max())), int(max(0, -d.min()))


def _back(order: NDArray[np.int64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.empty(len(order))
    out[order] = x
    return out


def solve(a: sparse.spmatrix | sparse.sparray, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """x with a x = rhs, for a square sparse ``a`` of symmetric structure that needs no
    pivoting (the fields' systems): :func:`band_solve` where the band is small enough
    (:data:`BAND_WORK`, :data:`BAND_CELLS`), else :func:`iterative_solve`."""
    if sparse.csr_matrix(a).shape[0] == 0:
        return _sized_empty(a, rhs)
    csr, order, b = _renumbered(a, rhs, 'solve')
    lower, upper = _half_bands(csr)
    n = csr.shape[0]
    if n * lower * upper <= BAND_WORK and n * (lower + upper + 1) <= BAND_CELLS:
        return _back(order, _band(csr, lower, upper, b, order))
    return _iterate(_sorted(a), np.ascontiguousarray(rhs, dtype=np.float64))


def _sized_empty(a: sparse.spmatrix | sparse.sparray, rhs: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
    if len(rhs) != 0 or sparse.csr_matrix(a).shape != (0, 0):
        msg = f'solve: a {sparse.csr_matrix(a).shape} system with {len(rhs)} right-hand sides'
        raise SimError(msg)
    return np.zeros(0)


def band_solve(a: sparse.spmatrix | sparse.sparray, rhs: NDArray[np.float64]
               ) -> NDArray[np.float64]:
    """x with a x = rhs by band LU without pivoting (any size: :func:`solve` chooses);
    raises SimError on a zero pivot."""
    if sparse.csr_matrix(a).shape[0] == 0:
        return _sized_empty(a, rhs)
    csr, order, b = _renumbered(a, rhs, 'band_solve')
    lower, upper = _half_bands(csr)
    return _back(order, _band(csr, lower, upper, b, order))


def iterative_solve(a: sparse.spmatrix | sparse.sparray, rhs: NDArray[np.float64]
                    ) -> NDArray[np.float64]:
    """x with a x = rhs by ILU(0)-preconditioned conjugate gradients (a symmetric ``a``) or
    BiCGSTAB (any other), the residual below
    :data:`TOLERANCE` of the right-hand side's norm; raises SimError if it gets no nearer in
    :data:`MAX_ITERATIONS` steps, or on a zero pivot."""
    csr = _sorted(a)
    n = csr.shape[0]
    if csr.shape != (n, n) or len(rhs) != n:
        msg = f'iterative_solve: a {csr.shape} system with {len(rhs)} right-hand sides'
        raise SimError(msg)
    if n == 0:
        return np.zeros(0)
    return _iterate(csr, np.ascontiguousarray(rhs, dtype=np.float64))


def _sorted(a: sparse.spmatrix | sparse.sparray) -> sparse.csr_matrix:
    """``a`` in CSR, duplicates summed, columns sorted, in its own numbering (the fields' is
    row by row over the grid, which suits the incomplete factorisation better than the
    band's renumbering)."""
    csr = sparse.csr_matrix(a, dtype=np.float64, copy=True)
    csr.sum_duplicates()
    csr.sort_indices()
    return csr


def _band(csr: sparse.csr_matrix, lower: int, upper: int, b: NDArray[np.float64],
          order: NDArray[np.int64]) -> NDArray[np.float64]:
    coo = csr.tocoo()
    x, pivot = _solve_kernel(csr.shape[0], lower, upper, coo.row.astype(np.int64),
                             coo.col.astype(np.int64), np.ascontiguousarray(coo.data), b)
    if pivot >= 0:
        msg = f'band_solve: the system is singular (zero pivot at unknown {int(order[pivot])})'
        raise SimError(msg)
    return x


def _iterate(csr: sparse.csr_matrix, b: NDArray[np.float64]) -> NDArray[np.float64]:
    indptr = csr.indptr.astype(np.int64)
    indices = csr.indices.astype(np.int64)
    data = np.ascontiguousarray(csr.data, dtype=np.float64)
    symmetric = (csr - csr.T).count_nonzero() == 0
    kernel = _cg_kernel if symmetric else _bicgstab_kernel
    x, status = kernel(indptr, indices, data, b, TOLERANCE, MAX_ITERATIONS)
    if status == -1:
        msg = 'iterative_solve: the system is singular (a zero pivot in its ILU(0))'
        raise SimError(msg)
    if status == -2:
        msg = (f'iterative_solve: no convergence to {TOLERANCE:g} in {MAX_ITERATIONS} '
               'iterations')
        raise SimError(msg)
    return x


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


@njit(cache=True)
def _ilu0(indptr: NDArray[np.int64], indices: NDArray[np.int64], data: NDArray[np.float64]
          ) -> tuple[NDArray[np.float64], NDArray[np.int64], bool]:
    """ILU(0) of a CSR matrix with sorted columns and every diagonal present: L (unit lower)
    and U in the matrix's own pattern; (values, the diagonal's position in each row, ok)."""
    n = len(indptr) - 1
    lu = data.copy()
    diag = np.full(n, -1, dtype=np.int64)
    where = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            if indices[p] == i:
                diag[i] = p
        if diag[i] < 0:
            return lu, diag, False
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            where[indices[p]] = p
        for p in range(indptr[i], diag[i]):
            k = indices[p]
            pivot = lu[diag[k]]
            if pivot == 0.0:
                return lu, diag, False
            factor = lu[p] / pivot
            lu[p] = factor
            for q in range(diag[k] + 1, indptr[k + 1]):
                at = where[indices[q]]
                if at >= 0:
                    lu[at] -= factor * lu[q]
                else:  # fill outside the pattern: most of it kept on the diagonal (MILU)
                    lu[diag[i]] -= MODIFIED * factor * lu[q]
        for p in range(indptr[i], indptr[i + 1]):
            where[indices[p]] = -1
        if lu[diag[i]] == 0.0:
            return lu, diag, False
    return lu, diag, True


@njit(cache=True)
def _precondition(indptr: NDArray[np.int64], indices: NDArray[np.int64],
                  lu: NDArray[np.float64], diag: NDArray[np.int64], r: NDArray[np.float64],
                  out: NDArray[np.float64]) -> None:
    """out = (L U)^-1 r: the two triangular solves of the ILU(0)."""
    n = len(r)
    for i in range(n):
        s = r[i]
        for p in range(indptr[i], diag[i]):
            s -= lu[p] * out[indices[p]]
        out[i] = s
    for i in range(n - 1, -1, -1):
        s = out[i]
        for p in range(diag[i] + 1, indptr[i + 1]):
            s -= lu[p] * out[indices[p]]
        out[i] = s / lu[diag[i]]


@njit(cache=True)
def _matvec(indptr: NDArray[np.int64], indices: NDArray[np.int64], data: NDArray[np.float64],
            x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    for i in range(len(out)):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += data[p] * x[indices[p]]
        out[i] = s


@njit(cache=True)
def _dot(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    s = 0.0
    for i in range(len(a)):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def _start(indptr: NDArray[np.int64], indices: NDArray[np.int64], data: NDArray[np.float64],
           b: NDArray[np.float64], tolerance: float
           ) -> tuple[NDArray[np.float64], NDArray[np.int64], float, int]:
    """The iterations' start: (the ILU(0), its diagonal, the residual to reach, 1), or status
    -1 for a zero pivot, 0 when b = 0 (x = 0 is the answer)."""
    lu, diag, ok = _ilu0(indptr, indices, data)
    if not ok:
        return lu, diag, 0.0, -1
    goal = tolerance * math.sqrt(_dot(b, b))
    return lu, diag, goal, 1 if goal > 0.0 else 0


@njit(cache=True)
def _shadow(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """BiCGSTAB's shadow residual: r plus a dense spread of its size (a gas source is one
    nonzero of the right-hand side, and a shadow residual as sparse as that breaks the
    iteration down on a large mine); the spread a fixed sequence in [0.5, 1.5)."""
    n = len(r)
    size = math.sqrt(_dot(r, r) / n) if n else 0.0
    out = np.empty(n)
    for i in range(n):
        frac = i * 0.6180339887498949
        out[i] = r[i] + size * (frac - math.floor(frac) + 0.5)
    return out


@njit(cache=True)
def _bicgstab_kernel(indptr: NDArray[np.int64], indices: NDArray[np.int64],
                     data: NDArray[np.float64], b: NDArray[np.float64], tolerance: float,
                     max_iterations: int) -> tuple[NDArray[np.float64], int]:
    """Right-preconditioned BiCGSTAB (van der Vorst) from x = 0; (x, iterations), or (x, -1)
    for a zero pivot of the ILU(0), (x, -2) when it did not converge."""
    n = len(b)
    x = np.zeros(n)
    lu, diag, goal, status = _start(indptr, indices, data, b, tolerance)
    if status <= 0:
        return x, status
    r = b.copy()
    r0 = _shadow(r)
    p, v = np.zeros(n), np.zeros(n)
    ph, sh, s, t = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    rho = alpha = omega = 1.0
    for it in range(1, max_iterations + 1):
        rho_next = _dot(r0, r)
        if rho_next == 0.0 or omega == 0.0:  # breakdown: restart from the present x
            _matvec(indptr, indices, data, x, t)
            for i in range(n):
                r[i] = b[i] - t[i]
                p[i] = 0.0
                v[i] = 0.0
            r0 = _shadow(r)
            rho = alpha = omega = 1.0
            rho_next = _dot(r0, r)
            if rho_next == 0.0:
                return x, it
        beta = (rho_next / rho) * (alpha / omega)
        rho = rho_next
        for i in range(n):
            p[i] = r[i] + beta * (p[i] - omega * v[i])
        _precondition(indptr, indices, lu, diag, p, ph)
        _matvec(indptr, indices, data, ph, v)
        r0v = _dot(r0, v)
        if r0v == 0.0 or r0v != r0v:
            return x, -2
        alpha = rho / r0v
        for i in range(n):
            s[i] = r[i] - alpha * v[i]
        if math.sqrt(_dot(s, s)) <= goal:
            for i in range(n):
                x[i] += alpha * ph[i]
            return x, it
        _precondition(indptr, indices, lu, diag, s, sh)
        _matvec(indptr, indices, data, sh, t)
        tt = _dot(t, t)
        omega = _dot(t, s) / tt if tt > 0.0 else 0.0
        for i in range(n):
            x[i] += alpha * ph[i] + omega * sh[i]
            r[i] = s[i] - omega * t[i]
        residual = math.sqrt(_dot(r, r))
        if residual <= goal:
            return x, it
        if residual != residual:
            return x, -2
    return x, -2


@njit(cache=True)
def _cg_kernel(indptr: NDArray[np.int64], indices: NDArray[np.int64], data: NDArray[np.float64],
               b: NDArray[np.float64], tolerance: float, max_iterations: int
               ) -> tuple[NDArray[np.float64], int]:
    """Conjugate gradients preconditioned by the ILU(0) (for a symmetric matrix it is the
    incomplete Cholesky factorisation, L D L^T) from x = 0; (x, iterations), or (x, -1) for a
    zero pivot, (x, -2) when it did not converge."""
    n = len(b)
    x = np.zeros(n)
    lu, diag, goal, status = _start(indptr, indices, data, b, tolerance)
    if status <= 0:
        return x, status
    r = b.copy()
    z = np.empty(n)
    q = np.empty(n)
    _precondition(indptr, indices, lu, diag, r, z)
    p = z.copy()
    rz = _dot(r, z)
    for it in range(1, max_iterations + 1):
        _matvec(indptr, indices, data, p, q)
        pq = _dot(p, q)
        if pq == 0.0 or pq != pq:
            return x, -2
        alpha = rz / pq
        for i in range(n):
            x[i] += alpha * p[i]
            r[i] -= alpha * q[i]
        if math.sqrt(_dot(r, r)) <= goal:
            return x, it
        _precondition(indptr, indices, lu, diag, r, z)
        rz_next = _dot(r, z)
        if rz == 0.0 or rz_next != rz_next:
            return x, -2
        beta = rz_next / rz
        rz = rz_next
        for i in range(n):
            p[i] = z[i] + beta * p[i]
    return x, -2
