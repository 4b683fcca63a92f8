"""Small sparse helpers: building CSC matrices quickly and solving small LPs (Clarabel, through
:func:`contactmip.mip.adapters.solve_conic`)."""
from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp

from contactmip.mip.adapters import solve_conic

from .errors import SolverError


def csc(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]
        ) -> sp.csc_matrix:
    """CSC matrix from COO triplets without duplicates (cheaper than scipy's COO conversion)."""
    order = np.lexsort((rows, cols))
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(cols, minlength=shape[1]), out=indptr[1:])
    return sp.csc_matrix((vals[order], rows[order].astype(np.int64), indptr), shape=shape)


def solve_lp(c: np.ndarray, A_ub: np.ndarray, b_ub: np.ndarray, nonneg: np.ndarray | None = None
             ) -> tuple[str, np.ndarray | None]:
    """min c^T x s.t. A_ub x <= b_ub and x_j >= 0 for j in `nonneg` (Clarabel). A_ub is dense, or
    a list of dense blocks of a block-diagonal matrix (many small LPs solved as one).

    Returns ("optimal", x), ("infeasible", None) or ("unbounded", None); other statuses raise.
    """
    blocks = A_ub if isinstance(A_ub, list) else [A_ub]
    M, m, n = _block_diagonal(blocks, np.asarray([] if nonneg is None else nonneg, np.int64))
    h = np.concatenate([b_ub, np.zeros(M.shape[0] - m)])
    ans = solve_conic(sp.csc_matrix((n, n)), np.asarray(c, float), M, h,
                      [clarabel.NonnegativeConeT(M.shape[0])], tol=1e-8)
    if ans.status == "error":
        raise SolverError(f"Clarabel returned {ans.message} on a {m}x{n} LP")
    return ans.status, ans.x


def _block_diagonal(blocks: list[np.ndarray], nonneg: np.ndarray):
    """(CSC of [blockdiag(blocks); -I rows of ``nonneg``], rows of the blocks, columns): the
    blocks' entries indexed all at once (a per-block nonzero() cost more than the LP)."""
    h = np.array([B.shape[0] for B in blocks])
    w = np.array([B.shape[1] for B in blocks])
    sizes = h * w
    vals = np.concatenate([B.ravel() for B in blocks] + [-np.ones(nonneg.size)])
    local = np.arange(sizes.sum()) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    width = np.repeat(w, sizes)
    m, n = int(h.sum()), int(w.sum())
    rows = np.concatenate([np.repeat(np.cumsum(h) - h, sizes) + local // width,
                           m + np.arange(nonneg.size)])
    cols = np.concatenate([np.repeat(np.cumsum(w) - w, sizes) + local % width, nonneg])
    keep = vals != 0
    return csc(rows[keep], cols[keep], vals[keep], (m + nonneg.size, n)), m, n
