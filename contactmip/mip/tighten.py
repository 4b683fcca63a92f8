"""Model-level bound tightening before big-M (``Model.compile(tighten=...)``): activity-based
propagation of linear rows, and optionally one LP per bound (thesis 5.3.2 names both the
interval bound and the LP bound on f(x)). The branch and bound's own root presolve is
:mod:`contactmip.mip.bnb.root_presolve`.

Both only ever return bounds implied by the rows, so the model's feasible set is unchanged;
a tighter box then gives a smaller M through interval arithmetic.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .adapters import highs_lp, new_highs
from .bigm import bigm_rows
from .errors import ModelError
from .kernels import csr_parts, propagate_rounds


class InfeasibleBounds(ModelError):
    """Propagation proved the rows infeasible (a lower bound crossed an upper bound)."""

    @classmethod
    def crossed(cls, j: int, lb: np.ndarray, ub: np.ndarray) -> "InfeasibleBounds":
        """The error for column ``j``, whose propagated lower bound exceeds its upper one."""
        return cls(f"bound propagation: variable {j} needs lb {lb[j]:.6g} > ub {ub[j]:.6g}")


class Propagator:
    """Activity-based bound propagation over fixed rows ``lo <= A x <= hi``: for each entry
    a_ij, a_ij x_j lies within the row's side minus the residual activity of its other terms
    over the box (compiled rounds: :func:`contactmip.mip.kernels.propagate_rounds`)."""

    def __init__(self, A: sp.spmatrix | sp.sparray, lo: np.ndarray, hi: np.ndarray):
        self.set_rows(A, lo, hi)

    def set_rows(self, A: sp.spmatrix | sp.sparray, lo: np.ndarray, hi: np.ndarray) -> None:
        """New rows (a controller tick re-linearised at its state)."""
        self.indptr, self.indices, self.data = csr_parts(A)
        self.m, self.n = A.shape
        self.lo = np.ascontiguousarray(lo, dtype=float)
        self.hi = np.ascontiguousarray(hi, dtype=float)

    def __call__(self, lb, ub, integer, rounds: int = 20, tol: float = 1e-9):
        """Tightened copies of ``lb, ub``; raises :class:`InfeasibleBounds` when a lower bound
        crosses an upper one. Each round carries bounds one row further (along a horizon, one
        time step per round)."""
        lb, ub, j = propagate_rounds(self.indptr, self.indices, self.data, self.lo, self.hi,
                                     np.asarray(lb, float), np.asarray(ub, float),
                                     np.asarray(integer, bool), int(rounds), float(tol))
        if j >= 0:
            raise InfeasibleBounds.crossed(j, lb, ub)
        return lb, ub


def propagate(A, lo, hi, lb, ub, integer, rounds: int = 20, tol: float = 1e-9):
    """Tighten ``lb, ub`` from rows ``lo <= A x <= hi`` (one-off :class:`Propagator`)."""
    return Propagator(A, lo, hi)(lb, ub, integer, rounds, tol)


def lp_bounds(A: sp.csr_array, lo, hi, lb, ub, columns: np.ndarray, tol: float = 1e-7):
    """Min and max of each listed column over the LP relaxation (HiGHS, warm-started)."""
    import highspy

    h = new_highs()
    lp = highs_lp(A, lo, hi, lb, ub)
    h.passModel(lp)
    lb, ub = lb.copy(), ub.copy()
    for j in columns:
        for sense in (1.0, -1.0):
            h.changeColCost(int(j), sense)
            h.run()
            status = h.getModelStatus()
            if status == highspy.HighsModelStatus.kInfeasible:
                raise InfeasibleBounds("LP relaxation is infeasible")
            if status != highspy.HighsModelStatus.kOptimal:
                continue
            v = h.getInfo().objective_function_value * sense
            if sense > 0 and v - tol * (1 + abs(v)) > lb[j]:
                lb[j] = v - tol * (1 + abs(v))
            if sense < 0 and v + tol * (1 + abs(v)) < ub[j]:
                ub[j] = v + tol * (1 + abs(v))
        h.changeColCost(int(j), 0.0)
    return lb, np.maximum(ub, lb)


def tighten_bounds(A, lo, hi, lb, ub, integer, implications, use_lp=False, rounds=3):
    """Alternate propagation with recomputed big-M rows (valid rows for any M from valid bounds);
    with ``use_lp`` also bound the variables the implications depend on by LP."""
    lb0, ub0 = lb.copy(), ub.copy()
    n = lb.size
    cols = np.unique(np.concatenate([imp.expr.widened(n).indices for imp in implications])) \
        if implications else np.zeros(0, dtype=int)
    cols = cols[~integer[cols]]
    for it in range(rounds):
        Ab, hb, _, _ = bigm_rows(implications, n, lb, ub)
        AA = sp.vstack([A, Ab], format="csr")
        LO = np.concatenate([lo, np.full(hb.size, -np.inf)])
        HI = np.concatenate([hi, hb])
        before = (lb.copy(), ub.copy())
        lb, ub = propagate(AA, LO, HI, lb, ub, integer)
        if use_lp and it == 0:
            lb, ub = lp_bounds(AA, LO, HI, lb, ub, cols)
        if np.allclose(before[0], lb, equal_nan=True) and np.allclose(before[1], ub, equal_nan=True):
            break
    changed = int(((lb > lb0 + 1e-9) | (ub < ub0 - 1e-9)).sum())
    return lb, ub, changed
