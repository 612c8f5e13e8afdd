"""The solvers of the roadway fields (swarm_sim.world.linear_solve): hand-solved systems, the
fields' kinds of matrix against a dense solve by the band LU and by the iterations, any
numbering, the choice between them, and the errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse
from swarm_sim.errors import SimError
from swarm_sim.world import linear_solve
from swarm_sim.world.linear_solve import band_solve, iterative_solve, solve


def _laplace_1d(n: int) -> sparse.csr_matrix:
    """-x[i-1] + 2 x[i] - x[i+1]: a corridor of n cells between two fixed ends."""
    return sparse.diags([-np.ones(n - 1), 2.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1],
                        format='csr')


def test_a_corridor_between_two_fixed_ends_is_linear() -> None:
    # phi = 1 at the intake end, 0 at the return end: phi_i = 1 - i / (n + 1) by hand.
    rhs = np.zeros(3)
    rhs[0] = 1.0
    np.testing.assert_allclose(band_solve(_laplace_1d(3), rhs), [0.75, 0.5, 0.25], rtol=0,
                               atol=1e-15)
    n = 50
    rhs = np.zeros(n)
    rhs[0] = 1.0
    want = 1.0 - np.arange(1, n + 1) / (n + 1)
    np.testing.assert_allclose(band_solve(_laplace_1d(n), rhs), want, rtol=0, atol=1e-14)


def test_a_two_by_two_system_by_hand() -> None:
    # 4x + y = 9, x + 3y = 5: x = 2, y = 1.
    a = sparse.csr_matrix(np.array([[4.0, 1.0], [1.0, 3.0]]))
    np.testing.assert_allclose(band_solve(a, np.array([9.0, 5.0])), [2.0, 1.0], rtol=0,
                               atol=1e-15)


def _grid_m_matrix(h: int, w: int, seed: int) -> sparse.csr_matrix:
    """A 5-point stencil on an h x w grid with random conductances, skewed as upwinding skews
    them, and a leak at one cell: a non-symmetric M-matrix whose columns are dominant."""
    rng = np.random.default_rng(seed)
    n = h * w
    a = sparse.lil_matrix((n, n))
    for r in range(h):
        for c in range(w):
            i = r * w + c
            for rr, cc in ((r, c + 1), (r + 1, c)):
                if rr < h and cc < w:
                    j = rr * w + cc
                    g, skew = rng.uniform(0.5, 2.0), rng.uniform(0.0, 1.0)
                    a[i, i] += g * (1 + skew)
                    a[j, i] -= g * (1 + skew)
                    a[j, j] += g
                    a[i, j] -= g
    a[n - 1, n - 1] += 1.0
    return a.tocsr()


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_a_grid_m_matrix_against_a_dense_solve(seed: int) -> None:
    a = _grid_m_matrix(7, 11, seed)
    rhs = np.random.default_rng(seed + 10).uniform(-1.0, 1.0, a.shape[0])
    want = np.linalg.solve(a.toarray(), rhs)
    got = band_solve(a, rhs)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


def test_the_numbering_of_the_unknowns_does_not_change_the_solution() -> None:
    a = _grid_m_matrix(6, 9, 4)
    rhs = np.random.default_rng(5).uniform(0.0, 1.0, a.shape[0])
    p = np.random.default_rng(6).permutation(a.shape[0])
    x = band_solve(a, rhs)
    y = band_solve(a[p][:, p], rhs[p])
    np.testing.assert_allclose(y, x[p], rtol=1e-12, atol=1e-14)


def test_errors() -> None:
    with pytest.raises(SimError, match='singular'):
        band_solve(sparse.csr_matrix(np.array([[1.0, 1.0], [1.0, 1.0]])), np.ones(2))
    with pytest.raises(SimError, match='right-hand sides'):
        band_solve(_laplace_1d(3), np.ones(4))
    assert band_solve(sparse.csr_matrix((0, 0)), np.zeros(0)).shape == (0,)


def _laplace_grid(h: int, w: int) -> tuple[sparse.csr_matrix, np.ndarray]:
    """The ventilation's kind of system: a grid Laplacian, phi = 1 on the west border's
    outside and 0 on the east's (symmetric, positive definite)."""
    n = h * w
    a = sparse.lil_matrix((n, n))
    rhs = np.zeros(n)
    for r in range(h):
        for c in range(w):
            i = r * w + c
            for rr, cc in ((r, c - 1), (r, c + 1), (r - 1, c), (r + 1, c)):
                if 0 <= rr < h and 0 <= cc < w:
                    a[i, i] += 1.0
                    a[i, rr * w + cc] -= 1.0
                elif cc < 0 or cc >= w:  # a fixed end: 1 west, 0 east
                    a[i, i] += 1.0
                    rhs[i] += 1.0 if cc < 0 else 0.0
    return a.tocsr(), rhs


def test_the_iterations_solve_both_kinds_of_system() -> None:
    a, rhs = _laplace_grid(9, 30)  # symmetric: conjugate gradients
    np.testing.assert_allclose(iterative_solve(a, rhs), np.linalg.solve(a.toarray(), rhs),
                               rtol=0, atol=1e-10)
    # The fixed values sit one cell beyond each border (a face of the same conductance), so
    # phi falls linearly from cell -1 (1) to cell w (0): (w - c) / (w + 1) by hand.
    col = np.arange(30)
    np.testing.assert_allclose(iterative_solve(a, rhs).reshape(9, 30),
                               np.tile((30 - col) / 31, (9, 1)), rtol=0, atol=1e-10)
    m = _grid_m_matrix(12, 17, 7)  # not symmetric: BiCGSTAB
    b = np.random.default_rng(8).uniform(0.0, 1.0, m.shape[0])
    np.testing.assert_allclose(iterative_solve(m, b), np.linalg.solve(m.toarray(), b),
                               rtol=1e-9, atol=1e-11)


def test_solve_takes_the_iterations_beyond_the_band_limit(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    m = _grid_m_matrix(10, 13, 9)
    b = np.random.default_rng(10).uniform(0.0, 1.0, m.shape[0])
    direct = solve(m, b)
    assert direct.tolist() == band_solve(m, b).tolist()  # small: the band LU, exactly
    monkeypatch.setattr(linear_solve, 'BAND_WORK', 0.0)
    iterated = solve(m, b)
    assert iterated.tolist() == iterative_solve(m, b).tolist()
    np.testing.assert_allclose(iterated, direct, rtol=1e-9, atol=1e-11)


def test_the_iterations_refuse_a_singular_system() -> None:
    with pytest.raises(SimError, match=r'singular|no convergence'):
        iterative_solve(sparse.csr_matrix(np.array([[1.0, 1.0], [1.0, 1.0]])), np.ones(2))
    with pytest.raises(SimError, match='right-hand sides'):
        iterative_solve(_laplace_1d(3), np.ones(2))
