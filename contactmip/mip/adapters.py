"""The solver adapters every package uses, each with one signature and the status words of
:data:`contactmip.outcome.STATUSES`: Clarabel for conic programs (:func:`solve_conic`), HiGHS for
LPs and QPs (:func:`highs_lp`, :func:`highs_qp`), and the factoring of a positive semidefinite
quadratic form into the weighted squares the models hold (:func:`psd_squares`).
"""
from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from .errors import ModelError
from .quiet import silenced_stdout


# -- Clarabel -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ConicAnswer:
    """A conic solve: ``status`` optimal | infeasible | unbounded | error, ``x`` when optimal,
    ``message`` Clarabel's own status word."""

    status: str
    x: np.ndarray | None
    message: str


def clarabel_settings(tol: float) -> clarabel.DefaultSettings:
    """Quiet settings with feasibility and (absolute and relative) gap tolerances ``tol``."""
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_feas = s.tol_gap_abs = s.tol_gap_rel = tol
    return s


def clarabel_status(word: str) -> str:
    """Clarabel's status word in the common vocabulary (an "almost" answer counts as the answer)."""
    if word in ("Solved", "AlmostSolved"):
        return "optimal"
    if "PrimalInfeasible" in word:
        return "infeasible"
    if "DualInfeasible" in word:
        return "unbounded"
    return "error"


def solve_conic(P, q, A, b, cones, tol: float) -> ConicAnswer:
    """min 0.5 x'P x + q.x s.t. b - A x in ``cones`` (Clarabel's form: ``P`` upper triangular
    CSC, ``cones`` Clarabel cone objects), at tolerance ``tol``."""
    sol = clarabel.DefaultSolver(P, q, A, b, cones, clarabel_settings(tol)).solve()
    word = str(sol.status)
    status = clarabel_status(word)
    return ConicAnswer(status, np.asarray(sol.x) if status == "optimal" else None, word)


# -- HiGHS ----------------------------------------------------------------------------------
def new_highs():
    """A HiGHS instance without its banner, with logging off. No "threads" option is set: HiGHS
    refuses to run when it differs from the thread count its first run in the process used."""
    import highspy

    with silenced_stdout():
        h = highspy.Highs()
    h.silent()
    return h


def highs_lp(A, lo, hi, lb, ub, cost=None):
    """The LP ``min cost.x s.t. lo <= A x <= hi, lb <= x <= ub`` as a ``highspy.HighsLp``
    (column-wise; infinite sides become HiGHS's infinity; ``cost`` None: zero)."""
    import highspy

    inf = highspy.kHighsInf
    n = np.size(lb)
    Ac = sp.csc_array(A)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, A.shape[0]
    lp.col_cost_ = np.zeros(n) if cost is None else np.asarray(cost, dtype=float)
    lp.col_lower_ = np.where(np.isfinite(lb), lb, -inf)
    lp.col_upper_ = np.where(np.isfinite(ub), ub, inf)
    lp.row_lower_ = np.where(np.isfinite(lo), lo, -inf)
    lp.row_upper_ = np.where(np.isfinite(hi), hi, inf)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = Ac.indptr.astype(np.int32)
    lp.a_matrix_.index_ = Ac.indices.astype(np.int32)
    lp.a_matrix_.value_ = Ac.data.astype(float)
    return lp


def highs_qp(lp, P):
    """``lp`` with the cost ``0.5 x'P x`` added, as a ``highspy.HighsModel`` (HiGHS reads the
    lower triangle column-wise)."""
    import highspy

    Pt = sp.csc_array(sp.tril(P))
    hess = highspy.HighsHessian()
    hess.dim_, hess.format_ = lp.num_col_, highspy.HessianFormat.kTriangular
    hess.start_ = Pt.indptr.astype(np.int32)
    hess.index_ = Pt.indices.astype(np.int32)
    hess.value_ = Pt.data.astype(float)
    model = highspy.HighsModel()
    model.lp_, model.hessian_ = lp, hess
    return model


# -- quadratic forms ------------------------------------------------------------------------
class NotConvex(ModelError):
    """A quadratic form with a negative eigenvalue; ``eigenvalue`` is the most negative one."""

    def __init__(self, eigenvalue: float):
        super().__init__(f"quadratic form is not convex (eigenvalue {eigenvalue:.3g})")
        self.eigenvalue = eigenvalue


def psd_squares(Q) -> tuple[np.ndarray, np.ndarray]:
    """``(R, w)`` with ``x'Qx = sum_i w_i (R x)_i^2`` for a symmetric positive semidefinite
    ``Q`` (its symmetric part is used): eigenvectors as rows of ``R``, eigenvalues above 1e-14
    of the largest as ``w``. Raises :class:`NotConvex` below -1e-9 of the largest."""
    Q = np.asarray(Q, dtype=float)
    lam, V = np.linalg.eigh(0.5 * (Q + Q.T))
    scale = max(1.0, float(np.abs(lam).max(initial=0.0)))
    if lam.min(initial=0.0) < -1e-9 * scale:
        raise NotConvex(float(lam.min()))
    keep = lam > 1e-14 * scale
    return V[:, keep].T, lam[keep]
