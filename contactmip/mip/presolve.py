"""Bound tightening before big-M: activity-based propagation of linear rows, and optionally one
LP per bound (thesis 5.3.2 names both the interval bound and the LP bound on f(x)).

Both only ever return bounds implied by the rows, so the model's feasible set is unchanged;
a tighter box then gives a smaller M through interval arithmetic.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .errors import ModelError


class InfeasibleBounds(ModelError):
    """Propagation proved the rows infeasible (a lower bound crossed an upper bound)."""


class Propagator:
    """Activity-based bound propagation over fixed rows ``lo <= A x <= hi``: for each entry
    a_ij, a_ij x_j lies within the row's side minus the residual activity of its other terms
    over the box. The row structure is sorted by column once, so a call (the branch and bound
    runs one per node) costs a few vectorised passes per round."""

    def __init__(self, A: sp.spmatrix | sp.sparray, lo: np.ndarray, hi: np.ndarray):
        A = sp.csr_array(A)
        rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
        order = np.argsort(A.indices, kind="stable")  # by column, rows ascending within
        keep = A.data[order] != 0
        order = order[keep]
        self.r, self.c, self.a = rows[order], A.indices[order], A.data[order]
        self.m = A.shape[0]
        self.pos = self.a > 0
        self.cols, self.starts = np.unique(self.c, return_index=True)
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.lo_r, self.hi_r = self.lo[self.r], self.hi[self.r]

    def activity(self, lb, ub):
        """Interval range [min, max] of each row's ``A x`` over the box (infinite where a term
        needs an infinite bound)."""
        lo_x = np.where(self.pos, lb[self.c], ub[self.c])
        hi_x = np.where(self.pos, ub[self.c], lb[self.c])
        fin_lo, fin_hi = np.isfinite(lo_x), np.isfinite(hi_x)
        amin = np.bincount(self.r, self.a * np.where(fin_lo, lo_x, 0.0), self.m).astype(float)
        amax = np.bincount(self.r, self.a * np.where(fin_hi, hi_x, 0.0), self.m).astype(float)
        amin[np.bincount(self.r, ~fin_lo, self.m) > 0] = -np.inf
        amax[np.bincount(self.r, ~fin_hi, self.m) > 0] = np.inf
        return amin, amax

    def __call__(self, lb, ub, integer, rounds: int = 20, tol: float = 1e-9):
        """Tightened copies of ``lb, ub``; raises :class:`InfeasibleBounds` when a lower bound
        crosses an upper one. Each round carries bounds one row further (along a horizon, one
        time step per round)."""
        r, c, a, pos, m = self.r, self.c, self.a, self.pos, self.m
        lb, ub = np.array(lb, dtype=float), np.array(ub, dtype=float)
        if not self.c.size:
            return lb, ub
        ints = np.flatnonzero(integer)
        for _ in range(rounds):
            lbc, ubc = lb[c], ub[c]
            lo_x = np.where(pos, lbc, ubc)  # value of x_j giving the entry's minimum contribution
            hi_x = np.where(pos, ubc, lbc)
            fin_lo, fin_hi = np.isfinite(lo_x), np.isfinite(hi_x)
            cmin = a * np.where(fin_lo, lo_x, 0.0)
            cmax = a * np.where(fin_hi, hi_x, 0.0)
            # residual activity of the row without entry (i, j); finite only if no other
            # infinite term
            minres = np.bincount(r, cmin, m)[r] - cmin
            maxres = np.bincount(r, cmax, m)[r] - cmax
            if not fin_lo.all():
                inf_min = ~fin_lo
                minres[np.bincount(r, inf_min, m)[r] - inf_min > 0] = -np.inf
            if not fin_hi.all():
                inf_max = ~fin_hi
                maxres[np.bincount(r, inf_max, m)[r] - inf_max > 0] = np.inf
            with np.errstate(invalid="ignore", divide="ignore"):
                from_hi = (self.hi_r - minres) / a  # a x_j <= hi - minres
                from_lo = (self.lo_r - maxres) / a  # a x_j >= lo - maxres
            new_ub = np.where(pos, from_hi, from_lo)
            new_lb = np.where(pos, from_lo, from_hi)
            new_ub += tol * (1 + np.abs(new_ub))
            new_lb -= tol * (1 + np.abs(new_lb))
            ub_n, lb_n = ub.copy(), lb.copy()
            # fmin/fmax ignore the NaNs of inf - inf, which bound nothing
            ub_n[self.cols] = np.fmin(ub[self.cols], np.fmin.reduceat(new_ub, self.starts))
            lb_n[self.cols] = np.fmax(lb[self.cols], np.fmax.reduceat(new_lb, self.starts))
            ub_n[ints] = np.floor(ub_n[ints] + 1e-6)
            lb_n[ints] = np.ceil(lb_n[ints] - 1e-6)
            if (lb_n > ub_n + 1e-7 * (1 + np.abs(ub_n))).any():
                j = int(np.argmax(lb_n - ub_n))
                raise InfeasibleBounds(f"bound propagation: variable {j} needs lb {lb_n[j]:.6g} > ub {ub_n[j]:.6g}")
            with np.errstate(invalid="ignore"):  # inf - inf where a bound stays infinite
                scale = 1e-6 * (1 + np.minimum(np.abs(ub_n), np.abs(lb_n)))
                moved = ((ub_n < ub - scale) | (lb_n > lb + scale)).any()
            lb, ub = np.minimum(lb_n, ub_n), ub_n
            if not moved:
                break
        return lb, ub


def propagate(A, lo, hi, lb, ub, integer, rounds: int = 20, tol: float = 1e-9):
    """Tighten ``lb, ub`` from rows ``lo <= A x <= hi`` (one-off :class:`Propagator`)."""
    return Propagator(A, lo, hi)(lb, ub, integer, rounds, tol)


def lp_bounds(A: sp.csr_array, lo, hi, lb, ub, columns: np.ndarray, tol: float = 1e-7):
    """Min and max of each listed column over the LP relaxation (HiGHS, warm-started)."""
    import highspy

    from .quiet import new_highs

    h = new_highs()
    h.setOptionValue("threads", 1)
    inf = highspy.kHighsInf
    n = lb.size
    Ac = sp.csc_array(A)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, A.shape[0]
    lp.col_cost_ = np.zeros(n)
    lp.col_lower_ = np.where(np.isfinite(lb), lb, -inf)
    lp.col_upper_ = np.where(np.isfinite(ub), ub, inf)
    lp.row_lower_ = np.where(np.isfinite(lo), lo, -inf)
    lp.row_upper_ = np.where(np.isfinite(hi), hi, inf)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = Ac.indptr.astype(np.int32)
    lp.a_matrix_.index_ = Ac.indices.astype(np.int32)
    lp.a_matrix_.value_ = Ac.data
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
    from .model import bigm_rows  # the same rows compile emits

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
