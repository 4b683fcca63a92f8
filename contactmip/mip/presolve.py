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
    over the box.

    The box is held as one vector ``B = [ub; -lb]``, so every bound is an upper bound and every
    update a minimum: an entry's minimum contribution to its row is ``-|a| B[k_min]`` and its
    maximum ``|a| B[k_max]``; the row's upper side bounds ``B[k_max]`` and its lower side
    ``B[k_min]``. The index arrays are built once per set of row values, so a round (the branch
    and bound runs a few per node) is a couple of dozen vectorised operations."""

    def __init__(self, A: sp.spmatrix | sp.sparray, lo: np.ndarray, hi: np.ndarray):
        A = sp.csr_array(A)
        self.m, self.n = A.shape
        self.indptr, self.indices = A.indptr.copy(), A.indices.copy()
        self.keep = np.flatnonzero(A.data)
        rows = np.repeat(np.arange(self.m), np.diff(A.indptr))
        self.r, self.c = rows[self.keep], A.indices[self.keep]
        self.rows2 = np.concatenate([self.r, self.r + self.m])  # min halves, then max halves
        self.pos = None  # signs the index arrays below were built for
        self._values(A.data, lo, hi)

    def _values(self, data, lo, hi):
        n, c, r = self.n, self.c, self.r
        a = np.asarray(data, float)[self.keep]
        pos = a > 0
        inv = 1.0 / np.abs(a)
        self.coef = np.concatenate([-np.abs(a), np.abs(a)])
        # candidate for B[target] = (hi - min residual) / |a|, then (max residual - lo) / |a|
        self.w = np.concatenate([inv, -inv])
        self.side = np.concatenate([np.asarray(hi, float)[r] * inv, -np.asarray(lo, float)[r] * inv])
        if self.pos is None or not np.array_equal(pos, self.pos):
            k_min = np.where(pos, n + c, c)  # B entry of the term's minimum
            k_max = np.where(pos, c, n + c)
            self.k = np.concatenate([k_min, k_max])
            target = np.concatenate([k_max, k_min])
            self.perm = np.argsort(target, kind="stable")
            self.targets, self.starts = np.unique(target[self.perm], return_index=True)
            self.pos = pos

    def set_rows(self, A: sp.csr_array, lo: np.ndarray, hi: np.ndarray) -> None:
        """New rows: only the values are replaced when ``A`` has the same nonzeros (a controller
        tick), else the structure is built again."""
        A = sp.csr_array(A)
        if np.array_equal(A.indptr, self.indptr) and np.array_equal(A.indices, self.indices) \
                and np.array_equal(np.flatnonzero(A.data), self.keep):
            self._values(A.data, lo, hi)
        else:
            self.__init__(A, lo, hi)

    def __call__(self, lb, ub, integer, rounds: int = 20, tol: float = 1e-9):
        """Tightened copies of ``lb, ub``; raises :class:`InfeasibleBounds` when a lower bound
        crosses an upper one. Each round carries bounds one row further (along a horizon, one
        time step per round)."""
        n, m2 = self.n, 2 * self.m
        B = np.concatenate([np.asarray(ub, float), -np.asarray(lb, float)])
        ints = np.flatnonzero(integer)
        ints2 = np.concatenate([ints, ints + n])
        for _ in range(rounds if self.r.size else 0):
            X = B[self.k]
            finite = np.isfinite(X)
            all_finite = np.count_nonzero(finite) == finite.size  # (cheaper than .all())
            C = self.coef * (X if all_finite else np.where(finite, X, 0.0))
            res = np.bincount(self.rows2, C, m2)[self.rows2] - C  # the row's other terms
            cand = self.side - self.w * res
            if not all_finite:  # another term of the row is unbounded: no bound from it
                inf = ~finite
                cand[np.bincount(self.rows2, inf, m2)[self.rows2] - inf > 0] = np.inf
            cand += tol * (1.0 + np.abs(cand))
            Bn = B.copy()
            # fmin ignores the NaNs of inf - inf, which bound nothing
            Bn[self.targets] = np.fmin(B[self.targets], np.fmin.reduceat(cand[self.perm], self.starts))
            Bn[ints2] = np.floor(Bn[ints2] + 1e-6)
            if np.count_nonzero(Bn[:n] + Bn[n:] < -1e-7 * (1 + np.abs(Bn[:n]))):  # ub < lb
                j = int(np.argmin(Bn[:n] + Bn[n:]))
                raise InfeasibleBounds(f"bound propagation: variable {j} needs lb {-Bn[n + j]:.6g} "
                                       f"> ub {Bn[j]:.6g}")
            big, big_n = np.minimum(B, 1e300), np.minimum(Bn, 1e300)  # no inf - inf below
            moved = np.count_nonzero(big_n < big - 1e-6 * (1.0 + np.abs(big_n)))
            B = Bn
            if not moved:
                break
        ub = B[:n]
        return np.minimum(-B[n:], ub), ub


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
