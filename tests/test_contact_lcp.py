"""Lemke's method against brute-force enumeration of complementary bases."""
import itertools

import numpy as np
import pytest

from contactmip.contact import InvalidStateError, LCPFailure, lemke
from contactmip.contact.lcp import lcp_residual


def enumerate_solutions(M, q, tol=1e-9):
    """Every solution from a complementary basis: for each subset S, z_S solves w_S = 0."""
    n = q.size
    sols = []
    for mask in itertools.product([0, 1], repeat=n):
        S = np.flatnonzero(mask)
        z = np.zeros(n)
        if S.size:
            try:
                z[S] = np.linalg.solve(M[np.ix_(S, S)], -q[S])
            except np.linalg.LinAlgError:
                continue
        w = M @ z + q
        if z.min() >= -tol and w.min() >= -tol:
            sols.append(z)
    return sols


def test_p_matrix_unique_solution_matches_enumeration():
    rng = np.random.default_rng(1)
    for _ in range(60):
        n = int(rng.integers(1, 7))
        A = rng.normal(size=(n, n))
        M = A @ A.T + 0.2 * np.eye(n) + (A - A.T)  # positive definite (non-symmetric): a P-matrix
        q = rng.normal(size=n)
        sols = enumerate_solutions(M, q)
        assert len(sols) == 1
        res = lemke(M, q)
        np.testing.assert_allclose(res.z, sols[0], atol=1e-8)
        assert lcp_residual(M, q, res.z) < 1e-9


def test_copositive_cases_solved_exactly_when_enumeration_finds_a_solution():
    rng = np.random.default_rng(2)
    solved = failed = 0
    for k in range(120):
        n = int(rng.integers(2, 7))
        if k % 2:  # positive semidefinite, rank deficient: copositive-plus, may be infeasible
            A = rng.normal(size=(n, max(1, n - 2)))
            M = A @ A.T
        else:  # elementwise non-negative (copositive), not PSD in general
            M = rng.uniform(0, 1, size=(n, n)) * (rng.uniform(size=(n, n)) < 0.6)
            M[np.diag_indices(n)] += 0.05
        q = rng.normal(size=n)
        sols = enumerate_solutions(M, q)
        if sols:
            res = lemke(M, q)
            assert lcp_residual(M, q, res.z) < 1e-8
            solved += 1
        else:
            with pytest.raises(LCPFailure):
                lemke(M, q)
            failed += 1
    assert solved > 20 and failed > 5  # both branches exercised


def test_degenerate_lcp_with_zero_gaps_and_repeated_rows():
    # resting-contact structure: zero gaps, duplicated friction rows; lexicographic rule needed
    rng = np.random.default_rng(3)
    for _ in range(30):
        J = rng.normal(size=(3, 4))
        J = np.vstack([J, J[:1], -J[1:2]])
        M = J @ J.T + 1e-3 * np.eye(J.shape[0])
        q = np.where(rng.uniform(size=J.shape[0]) < 0.5, 0.0, rng.normal(size=J.shape[0]))
        res = lemke(M, q)
        assert lcp_residual(M, q, res.z) < 1e-8
        assert enumerate_solutions(M, q)


def test_bad_data_is_a_typed_error():
    with pytest.raises(InvalidStateError):
        lemke(np.eye(2), np.array([np.nan, 1.0]))
    with pytest.raises(InvalidStateError):
        lemke(np.eye(3), np.ones(2))


def test_round_off_negative_q_is_solved_by_zero_without_pivoting():
    # a gap that is zero up to round-off on a degenerate (zero) column: w = 0 is the solution
    M = np.array([[0.0, 0.0], [0.0, 1.0]])
    q = np.array([-1.8e-14, 0.5])
    res = lemke(M, q)
    np.testing.assert_array_equal(res.z, 0.0)
    assert res.residual <= 1e-13
