"""Small sparse helpers for Clarabel: building CSC matrices quickly and solving small LPs."""
from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp

from .errors import SolverError


def csc(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]
        ) -> sp.csc_matrix:
    """CSC matrix from COO triplets without duplicates (cheaper than scipy's COO conversion)."""
    order = np.lexsort((rows, cols))
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(cols, minlength=shape[1]), out=indptr[1:])
    return sp.csc_matrix((vals[order], rows[order].astype(np.int64), indptr), shape=shape)


def settings(tol: float = 1e-8) -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_feas = s.tol_gap_abs = s.tol_gap_rel = tol
    return s


def solve_lp(c: np.ndarray, A_ub: np.ndarray, b_ub: np.ndarray, nonneg: np.ndarray | None = None
             ) -> tuple[str, np.ndarray | None]:
    """min c^T x s.t. A_ub x <= b_ub and x_j >= 0 for j in `nonneg` (Clarabel). A_ub is dense, or
    a list of dense blocks of a block-diagonal matrix (many small LPs solved as one).

    Returns ("optimal", x), ("infeasible", None) or ("unbounded", None); other statuses raise.
    """
    blocks = A_ub if isinstance(A_ub, list) else [A_ub]
    m, n = sum(B.shape[0] for B in blocks), sum(B.shape[1] for B in blocks)
    nonneg = np.asarray([] if nonneg is None else nonneg, dtype=np.int64)
    r, k, v, i0, j0 = [], [], [], 0, 0
    for B in blocks:
        bi, bj = np.nonzero(B)
        r.append(bi + i0)
        k.append(bj + j0)
        v.append(B[bi, bj])
        i0, j0 = i0 + B.shape[0], j0 + B.shape[1]
    r, k, v = np.concatenate(r), np.concatenate(k), np.concatenate(v)
    rows = np.concatenate([r, m + np.arange(nonneg.size)])
    cols = np.concatenate([k, nonneg])
    vals = np.concatenate([v, -np.ones(nonneg.size)])
    M = csc(rows, cols, vals, (m + nonneg.size, n))
    h = np.concatenate([b_ub, np.zeros(nonneg.size)])
    solver = clarabel.DefaultSolver(sp.csc_matrix((n, n)), np.asarray(c, float), M, h,
                                    [clarabel.NonnegativeConeT(m + nonneg.size)], settings())
    sol = solver.solve()
    status = str(sol.status)
    if status in ("Solved", "AlmostSolved"):
        return "optimal", np.asarray(sol.x)
    if "PrimalInfeasible" in status:
        return "infeasible", None
    if "DualInfeasible" in status:
        return "unbounded", None
    raise SolverError(f"Clarabel returned {status} on a {m}x{n} LP")
