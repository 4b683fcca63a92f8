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


def propagate(A: sp.csr_array, lo, hi, lb, ub, integer, rounds: int = 20, tol: float = 1e-9):
    """Tighten ``lb, ub`` from rows ``lo <= A x <= hi``; returns new (lb, ub)."""
    A = sp.coo_array(A)
    r, c, a = A.row, A.col, A.data
    lb, ub = lb.copy(), ub.copy()
    m = A.shape[0]
    for _ in range(rounds):
        lo_x = np.where(a > 0, lb[c], ub[c])  # value of x_j giving the minimum contribution
        hi_x = np.where(a > 0, ub[c], lb[c])
        cmin, cmax = a * np.where(np.isfinite(lo_x), lo_x, 0), a * np.where(np.isfinite(hi_x), hi_x, 0)
        inf_min, inf_max = ~np.isfinite(lo_x), ~np.isfinite(hi_x)
        minact = np.bincount(r, cmin, m)
        maxact = np.bincount(r, cmax, m)
        nmin = np.bincount(r, inf_min, m)
        nmax = np.bincount(r, inf_max, m)
        # residual activity of the row without entry (i, j); finite only if no other infinite term
        minres = np.where(nmin[r] - inf_min == 0, minact[r] - cmin, -np.inf)
        maxres = np.where(nmax[r] - inf_max == 0, maxact[r] - cmax, np.inf)
        with np.errstate(invalid="ignore", divide="ignore"):
            from_hi = (hi[r] - minres) / a  # a x_j <= hi - minres
            from_lo = (lo[r] - maxres) / a  # a x_j >= lo - maxres
        new_ub = np.where(a > 0, from_hi, from_lo)
        new_lb = np.where(a > 0, from_lo, from_hi)
        new_ub[np.isnan(new_ub)] = np.inf
        new_lb[np.isnan(new_lb)] = -np.inf
        ub_n, lb_n = ub.copy(), lb.copy()
        np.minimum.at(ub_n, c, new_ub + tol * (1 + np.abs(new_ub)))
        np.maximum.at(lb_n, c, new_lb - tol * (1 + np.abs(new_lb)))
        ub_n[integer] = np.floor(ub_n[integer] + 1e-6)
        lb_n[integer] = np.ceil(lb_n[integer] - 1e-6)
        with np.errstate(invalid="ignore"):  # inf - inf where a bound stays infinite
            gain = np.maximum(ub - ub_n, lb_n - lb)
        scale = 1 + np.minimum(np.abs(ub_n), np.abs(lb_n))
        lb, ub = lb_n, ub_n
        if (lb > ub + 1e-7 * (1 + np.abs(ub))).any():
            j = int(np.argmax(lb - ub))
            raise InfeasibleBounds(f"bound propagation: variable {j} needs lb {lb[j]:.6g} > ub {ub[j]:.6g}")
        lb = np.minimum(lb, ub)
        if not (np.nan_to_num(gain, posinf=1.0) > 1e-6 * scale).any():
            break
    return lb, ub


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
