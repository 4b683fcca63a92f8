"""Lemke's complementary pivoting method for one LCP (thesis 5.3.1; Stewart-Trinkle steps).

Finds ``z >= 0`` with ``w = M z + q >= 0`` and ``w' z = 0``. Degeneracy (many zero gaps, as at a
resting contact) is resolved by the lexicographic minimum-ratio rule, which cannot cycle. The
basis found is re-solved from the original data, and the answer is returned only if it passes
an independent check of non-negativity and complementarity; otherwise :class:`LCPFailure`
(ray termination means no solution was reachable from this start; for a copositive-plus ``M``
it proves that the LCP has no solution).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidStateError, LCPFailure


@dataclass
class LCPResult:
    """A verified solution: ``w = M z + q``; ``residual`` is the worst of ``-z, -w, min(z, w)``."""

    z: np.ndarray
    w: np.ndarray
    pivots: int
    residual: float


def lcp_residual(M, q, z) -> float:
    """Worst violation of ``z >= 0``, ``M z + q >= 0`` and ``min(z, Mz + q) = 0``."""
    w = M @ z + q
    return float(max(0.0, -z.min(initial=0.0), -w.min(initial=0.0),
                     np.abs(np.minimum(z, w)).max(initial=0.0)))


def lemke(M, q, max_pivots: int | None = None, tol: float = 1e-9) -> LCPResult:
    """Solve the LCP ``(M, q)`` with covering vector ``d = 1``; ``tol`` is relative to the data."""
    M = np.asarray(M, dtype=float)
    q = np.asarray(q, dtype=float).reshape(-1)
    n = q.size
    if M.shape != (n, n):
        raise InvalidStateError(f"LCP matrix has shape {M.shape}, expected {(n, n)}")
    if not (np.isfinite(M).all() and np.isfinite(q).all()):
        raise InvalidStateError("LCP data contains NaN or inf")
    scale = max(1.0, float(np.abs(M).max(initial=0.0)), float(np.abs(q).max(initial=0.0)))
    if (q >= -tol * scale).all():  # w = 0 solves it (a gap that is zero up to round-off)
        return LCPResult(np.zeros(n), np.maximum(q, 0.0), 0, float(max(0.0, -q.min(initial=0.0))))
    max_pivots = max_pivots or 50 * (n + 1) + 100
    z0 = 2 * n
    # tableau of  w - M z - d z0 = q : columns w (0..n-1), z (n..2n-1), z0 (2n), rhs
    T = np.hstack([np.eye(n), -M, -np.ones((n, 1)), q[:, None]])
    basis = np.arange(n)
    piv_tol = 1e-12 * scale

    def pivot(r, c):
        T[r] /= T[r, c]
        col = T[:, c].copy()
        col[r] = 0.0
        T[:] -= np.outer(col, T[r])
        leaving = basis[r]
        basis[r] = c
        return leaving

    # first pivot: z0 enters at the level making the most negative q_i zero
    ratios = -q
    cand = np.flatnonzero(ratios >= ratios.max() - 1e-12 * scale)
    leaving = pivot(int(cand[-1]), z0)
    for pivots in range(1, max_pivots + 1):
        entering = leaving + n if leaving < n else leaving - n  # complement of the leaving var
        col = T[:, entering]
        rows = np.flatnonzero(col > piv_tol)
        if rows.size == 0:
            raise LCPFailure(f"Lemke: ray termination after {pivots} pivots (no blocking row for "
                             f"variable {entering}); no solution reachable")
        r = _lexicographic_row(T, rows, col, basis, z0, n, scale)
        leaving = pivot(r, entering)
        if leaving == z0:
            return _verified(M, q, basis, n, pivots, tol * scale)
    raise LCPFailure(f"Lemke: no termination within {max_pivots} pivots")


def _lexicographic_row(T, rows, col, basis, z0, n, scale):
    """Blocking row by the lexicographic minimum ratio of ``[rhs, B^-1] / col``; z0 first."""
    ratio = T[rows, -1] / col[rows]
    cand = rows[ratio <= ratio.min() + 1e-12 * scale]
    if cand.size > 1:
        hit = cand[basis[cand] == z0]
        if hit.size:
            return int(hit[0])
        for j in range(n):  # columns of the w block hold B^-1
            vals = T[cand, j] / col[cand]
            cand = cand[vals <= vals.min() + 1e-14 * scale]
            if cand.size == 1:
                break
    return int(cand[0])


def _verified(M, q, basis, n, pivots, tol) -> LCPResult:
    """Re-solve the final basis from the original data and check the answer independently."""
    A = np.hstack([np.eye(n), -M])
    try:
        xb = np.linalg.solve(A[:, basis], q)
    except np.linalg.LinAlgError as err:
        raise LCPFailure(f"Lemke: final basis is singular ({err})") from None
    x = np.zeros(2 * n)
    x[basis] = xb
    z = np.maximum(x[n:], 0.0)
    res = lcp_residual(M, q, z)
    if res > tol:
        raise LCPFailure(f"Lemke: final residual {res:.3g} above tolerance {tol:.3g}")
    return LCPResult(z, M @ z + q, pivots, res)
