"""Big-M rows of the logical constraints and the interval arithmetic that sizes M (thesis
5.3.2, eqs. 5.6-5.7, M from interval arithmetic over the variables' bounds as ConditionalJuMP.jl
does): ``z == when => lo <= expr <= hi`` becomes ``expr - hi <= M (1 - z)`` (or ``<= M z``),
M the range of ``expr`` over the column box.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import UnboundedBigMError
from .expr import Affine
from .kernels import csr_parts, interval_rows


@dataclass
class Implication:
    """``z == when  =>  lo <= expr <= hi`` row-wise (one binary per row, or one for all)."""

    z: np.ndarray  # column index of the binary, per row
    when: int
    expr: Affine
    lo: np.ndarray
    hi: np.ndarray
    name: str


@dataclass
class BigMReport:
    """What compile did: the M of every big-M row, before and after bound tightening."""

    names: list[str]
    M_interval: np.ndarray  # from the bounds as given
    M: np.ndarray  # from the bounds after tightening (== M_interval without tightening)
    tighten: str
    bounds_tightened: int
    time: float
    infeasible: str = ""  # set when tightening proved the rows infeasible

    def summary(self) -> dict:
        def stats(a):
            return {"median": float(np.median(a)) if a.size else 0.0,
                    "max": float(a.max()) if a.size else 0.0}
        return {"rows": int(self.M.size), "tighten": self.tighten, "time": self.time,
                "bounds_tightened": self.bounds_tightened,
                "M_interval": stats(self.M_interval), "M": stats(self.M)}


def interval_range(E: sp.csr_array, c, lb: np.ndarray, ub: np.ndarray):
    """Interval-arithmetic range [lo, hi] of each row of ``E x + c`` over the box [lb, ub]; a
    row is unbounded on a side where one of its terms needs an infinite bound."""
    indptr, indices, data = csr_parts(E)
    c = np.broadcast_to(np.asarray(c, dtype=float), (E.shape[0],)).copy()
    return interval_rows(indptr, indices, data, c, np.asarray(lb, float), np.asarray(ub, float))


def interval_sides(imp: Implication, lb, ub, var_name):
    """M for the hi side (max expr - hi) and the lo side (lo - min expr) of an implication."""
    E = imp.expr.widened(lb.size)
    lo_e, hi_e = interval_range(E, imp.expr.c, lb, ub)
    with np.errstate(invalid="ignore"):  # inf - inf on rows without that side
        M_hi = np.where(np.isfinite(imp.hi), hi_e - imp.hi, 0.0)
        M_lo = np.where(np.isfinite(imp.lo), imp.lo - lo_e, 0.0)
    for M, side, bound in ((M_hi, "upper", imp.hi), (M_lo, "lower", imp.lo)):
        bad = np.isfinite(bound) & ~np.isfinite(M)
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            row = E[[r]]
            cols, vals = row.indices, row.data
            need_ub = (vals > 0) if side == "upper" else (vals < 0)
            culprit = [j for j, up in zip(cols, need_ub) if not np.isfinite(ub[j] if up else lb[j])][0]
            which = "upper" if ((vals[list(cols).index(culprit)] > 0) == (side == "upper")) else "lower"
            raise UnboundedBigMError(var_name(int(culprit)), which, f"{imp.name}[{r}]")
    return M_hi, M_lo


def interval_M(imp: Implication, lb, ub, var_name) -> np.ndarray:
    M_hi, M_lo = interval_sides(imp, lb, ub, var_name)
    parts = []
    if np.isfinite(imp.hi).any():
        parts.append(np.maximum(M_hi[np.isfinite(imp.hi)], 0.0))
    if np.isfinite(imp.lo).any():
        parts.append(np.maximum(M_lo[np.isfinite(imp.lo)], 0.0))
    return np.concatenate(parts) if parts else np.zeros(0)


def bigm_rows(implications, n, lb, ub, var_name=str):
    """Big-M rows of all implications: ``expr - hi <= M (1 - z)`` (when=1) or ``<= M z``
    (when=0), and the same for the lower side; returns (A, hi, M, row names). The rows are
    assembled as one set of triplets (the expressions' own, plus the z column of each row)."""
    r_all, c_all, v_all, rhs_all, M_all, names, start = [], [], [], [], [], [], 0
    for imp in implications:
        M_hi, M_lo = interval_sides(imp, lb, ub, var_name)
        e = imp.expr
        for side, M, sign, rhs in (("hi", M_hi, 1.0, imp.hi), ("lo", M_lo, -1.0, -imp.lo)):
            finite = np.isfinite(rhs)
            rows = np.flatnonzero(finite)
            if not rows.size:
                continue
            Mr = np.maximum(M[rows], 0.0)
            new_row = np.cumsum(finite) - 1 + start        # the expression's row -> its big-M row
            keep = finite[e.rows]
            # sign*expr - rhs <= M (1 - z)  <=>  sign*expr + M z <= rhs + M     (when = 1)
            # sign*expr - rhs <= M z        <=>  sign*expr - M z <= rhs         (when = 0)
            r_all += [new_row[e.rows[keep]], start + np.arange(rows.size)]
            c_all += [e.cols[keep], imp.z[rows]]
            v_all += [sign * e.vals[keep], Mr if imp.when == 1 else -Mr]
            rhs_all.append(rhs[rows] + (Mr if imp.when == 1 else 0.0))
            M_all.append(Mr)
            names += [f"{imp.name}.{side}"] * rows.size
            start += rows.size
    if not rhs_all:
        return sp.csr_array((0, n)), np.zeros(0), np.zeros(0), []
    A = sp.csr_array((np.concatenate(v_all), (np.concatenate(r_all), np.concatenate(c_all))),
                     shape=(start, n))
    A.eliminate_zeros()     # e.g. a z entry whose M is 0: the row never binds
    return A, np.concatenate(rhs_all), np.concatenate(M_all), names
