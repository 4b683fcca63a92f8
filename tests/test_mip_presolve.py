"""Bound propagation (contactmip.mip.tighten.Propagator): every bound it returns is implied by
the rows (checked by LP min/max of each column), infeasibility claims are LP-infeasible, and
interval row ranges match a dense evaluation."""
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog

from contactmip.mip.kernels import csr_parts, violations
from contactmip.mip.bigm import interval_range
from contactmip.mip.tighten import InfeasibleBounds, Propagator


def random_rows(rng):
    m, n = rng.integers(1, 7), rng.integers(1, 7)
    A = sp.random(m, n, density=0.6, random_state=rng, data_rvs=lambda k: rng.normal(size=k)).toarray()
    lb = np.where(rng.random(n) < 0.2, -np.inf, rng.uniform(-3, 0, n))
    ub = np.where(rng.random(n) < 0.2, np.inf, rng.uniform(0, 3, n))
    lo = np.where(rng.random(m) < 0.5, -np.inf, rng.uniform(-2, 0, m))
    hi = np.where(rng.random(m) < 0.3, np.inf, rng.uniform(-1, 2, m))
    return A, lo, hi, lb, ub


def lp(A, lo, hi, lb, ub, c):
    fh, fl = np.isfinite(hi), np.isfinite(lo)
    A_ub = np.vstack([A[fh], -A[fl]])
    b_ub = np.concatenate([hi[fh], -lo[fl]])
    bounds = list(zip(np.where(np.isfinite(lb), lb, None), np.where(np.isfinite(ub), ub, None)))
    return linprog(c, A_ub=A_ub if b_ub.size else None, b_ub=b_ub if b_ub.size else None,
                   bounds=bounds)


def test_propagated_bounds_contain_the_lp_range_of_every_column():
    rng = np.random.default_rng(1)
    checked = tightened = infeasible = 0
    for _ in range(150):
        A, lo, hi, lb, ub = random_rows(rng)
        n = lb.size
        try:
            L, U = Propagator(sp.csr_array(A), lo, hi)(lb, ub, np.zeros(n, bool))
        except InfeasibleBounds:
            assert lp(A, lo, hi, lb, ub, np.zeros(n)).status == 2  # LP agrees: infeasible
            infeasible += 1
            continue
        assert (L <= U).all()
        tightened += int(((L > lb) | (U < ub)).sum())
        for j in range(n):
            for s in (1.0, -1.0):
                c = np.zeros(n)
                c[j] = s
                r = lp(A, lo, hi, lb, ub, c)
                if r.status == 0:
                    v = r.x[j]
                    assert L[j] - 1e-6 * (1 + abs(v)) <= v <= U[j] + 1e-6 * (1 + abs(v))
                    checked += 1
    assert checked > 300 and tightened > 50 and infeasible > 0


def test_bounds_travel_one_row_per_round_and_integers_round():
    # x0 in [0, 1], x_{k+1} = x_k + 0.5: after r rounds x_r is known, x_{r+1} not yet
    n = 6
    A = sp.csr_array(np.eye(n, k=1)[:-1] - np.eye(n)[:-1])
    lo = hi = np.full(n - 1, 0.5)
    lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    lb[0], ub[0] = 0.0, 1.0
    prop = Propagator(A, lo, hi)
    L, U = prop(lb, ub, np.zeros(n, bool), rounds=2)
    assert np.isfinite(U[:3]).all() and not np.isfinite(U[3:]).any()
    L, U = prop(lb, ub, np.arange(n) == 5)
    # x5 in [2.5, 3.5] and integer, so x5 = 3, which propagates back to x0 = 0.5
    assert L[5] == U[5] == 3.0
    np.testing.assert_allclose(L, 0.5 + 0.5 * np.arange(n), atol=1e-7)
    np.testing.assert_allclose(U, 0.5 + 0.5 * np.arange(n), atol=1e-7)


def test_interval_range_matches_a_dense_evaluation():
    rng = np.random.default_rng(2)
    for _ in range(50):
        A, lo, hi, lb, ub = random_rows(rng)
        amin, amax = interval_range(sp.csr_array(A), 0.0, lb, ub)
        with np.errstate(invalid="ignore"):
            terms_min = np.where(A > 0, A * lb, np.where(A < 0, A * ub, 0.0))
            terms_max = np.where(A > 0, A * ub, np.where(A < 0, A * lb, 0.0))
        np.testing.assert_allclose(amin, terms_min.sum(axis=1))
        np.testing.assert_allclose(amax, terms_max.sum(axis=1))


def test_violations_match_a_dense_evaluation_and_nan_is_infinitely_bad():
    rng = np.random.default_rng(4)
    for _ in range(50):
        A, lo, hi, lb, ub = random_rows(rng)
        A[rng.random(A.shape) < 0.2] = 0.0
        n = lb.size
        integer = rng.random(n) < 0.5
        x = rng.normal(size=n) * 2
        rows, bounds, ints = violations(*csr_parts(sp.csr_array(A)), lo, hi, lb, ub, integer, x)
        Ax = A @ x
        assert rows == pytest.approx(max(0.0, (lo - Ax).max(), (Ax - hi).max()), abs=1e-12)
        assert bounds == max(0.0, (lb - x).max(), (x - ub).max())
        assert ints == max(0.0, np.abs(x - np.round(x))[integer].max(initial=0.0))
        x[rng.integers(n)] = np.nan
        assert violations(*csr_parts(sp.csr_array(A)), lo, hi, lb, ub, integer, x)[1] == np.inf


def test_explicit_zeros_in_the_rows_change_nothing():
    rng = np.random.default_rng(6)
    for _ in range(50):
        A, lo, hi, lb, ub = random_rows(rng)
        dense = sp.csr_array(A)
        full = sp.csr_array(np.where(A == 0, 1.0, A))
        full.data[(A == 0).ravel()] = 0.0  # every entry stored, A's zeros as explicit zeros
        assert full.nnz == A.size
        ints = rng.random(lb.size) < 0.3
        for E in (dense, full):
            np.testing.assert_array_equal(interval_range(E, 0.0, lb, ub)[0],
                                          interval_range(dense, 0.0, lb, ub)[0])
        try:
            want = Propagator(dense, lo, hi)(lb, ub, ints)
        except InfeasibleBounds:
            with pytest.raises(InfeasibleBounds):
                Propagator(full, lo, hi)(lb, ub, ints)
            continue
        got = Propagator(full, lo, hi)(lb, ub, ints)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
