"""StaticLU against dense LAPACK solves; small pivots are refused; the Jacobian falls back."""

import numpy as np
import pytest
import scipy.sparse as sp

from synergrid.network import Jacobian, ybus
from synergrid.network.sparselu import StaticLU


def random_pattern(n, density, rng, symmetric):
    A = sp.random(n, n, density=density, random_state=rng, format="coo")
    if symmetric:
        A = A + A.T
    A = (A + sp.diags(rng.uniform(1.0, 2.0, n) * (1 + abs(A).sum(axis=1).A1))).tocoo()
    A.sum_duplicates()
    return A


@pytest.mark.parametrize("n,density,symmetric", [(1, 1.0, True), (8, 0.3, True),
                                                 (60, 0.05, True), (200, 0.01, True),
                                                 (60, 0.05, False), (120, 0.02, False)])
def test_solves_match_a_dense_solve(n, density, symmetric):
    rng = np.random.default_rng(n)
    A = random_pattern(n, density, rng, symmetric)
    shuffle = rng.permutation(A.nnz)             # values may come in any entry order
    lu = StaticLU(A.row[shuffle], A.col[shuffle], n)
    dense = A.toarray()
    for _ in range(3):                            # same pattern, new values each time
        values = A.data[shuffle] * rng.uniform(0.5, 1.5, A.nnz)
        M = sp.coo_matrix((values, (A.row[shuffle], A.col[shuffle])), shape=(n, n)).toarray()
        assert np.array_equal(M != 0, dense != 0)
        b = rng.normal(size=n)
        x = lu.solve(values, b)
        np.testing.assert_allclose(x, np.linalg.solve(M, b), rtol=1e-10, atol=1e-12)
    assert lu.fill >= np.count_nonzero(dense + dense.T)


def test_tridiagonal_has_no_fill():
    n = 50
    rows = np.r_[np.arange(n), np.arange(n - 1), np.arange(1, n)]
    cols = np.r_[np.arange(n), np.arange(1, n), np.arange(n - 1)]
    assert StaticLU(rows, cols, n).fill == rows.size


@pytest.mark.parametrize("values", [[0.0, 1.0, 1.0, 0.0], [1e-20, 1.0, 1.0, 1e-20]])
def test_a_small_pivot_is_refused(values):
    lu = StaticLU(np.array([0, 0, 1, 1]), np.array([0, 1, 0, 1]), 2)
    assert lu.solve(np.array(values), np.array([1.0, 2.0])) is None
    # and the next solve with good values is not disturbed by the failed one
    x = lu.solve(np.array([2.0, 1.0, 1.0, 3.0]), np.array([1.0, 2.0]))
    np.testing.assert_allclose(x, np.linalg.solve([[2, 1], [1, 3]], [1, 2]), rtol=1e-14)


def test_jacobian_falls_back_to_pivoting_when_refused():
    from test_powerflow import meshed_case

    Y = ybus(meshed_case())
    jac = Jacobian(Y, np.array([1, 2, 3, 4]), np.array([2, 3]))
    rng = np.random.default_rng(3)
    V, theta, rhs = rng.uniform(0.9, 1.1, 5), rng.uniform(-0.2, 0.2, 5), rng.normal(size=6)
    expected = np.linalg.solve(jac(V, theta).toarray(), rhs)
    np.testing.assert_allclose(jac.solve(V, theta, rhs), expected, rtol=1e-10)
    jac.lu.pivot_tol = np.inf                    # every pivot refused: SuperLU answers
    assert jac.lu.solve(jac.values(V, theta), rhs) is None
    np.testing.assert_allclose(jac.solve(V, theta, rhs), expected, rtol=1e-10)
