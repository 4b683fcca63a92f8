"""The convex relaxation of a compiled model (integrality dropped), solved with Clarabel.

Used to complete a partial warm start (binaries given, continuous values found), as the
independent reference for brute-force tests, and for relaxation bounds. Integrality is dropped;
columns listed in ``fix`` are pinned to the given values.
"""
from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from .adapters import solve_conic
from .standard import StandardForm


@dataclass
class RelaxationSolution:
    """The relaxation's answer: status optimal | infeasible | unbounded | error."""

    status: str
    x: np.ndarray | None
    objective: float


def solve_relaxation(std: StandardForm, fix: dict[int, float] | None = None,
                     lb: np.ndarray | None = None,
                     ub: np.ndarray | None = None) -> RelaxationSolution:
    """min cost s.t. rows, cones and bounds (optionally replaced by ``lb``/``ub``), ints relaxed."""
    n = std.n
    lb = (std.lb if lb is None else lb).copy()
    ub = (std.ub if ub is None else ub).copy()
    if fix:
        cols = np.fromiter(fix.keys(), dtype=int)
        vals = np.fromiter(fix.values(), dtype=float)
        lb[cols], ub[cols] = vals, vals
    if (lb > ub + 1e-9).any():
        return RelaxationSolution("infeasible", None, np.inf)
    P, p, const = std.qp()
    eye = sp.identity(n, format="csr")

    # equality rows: rows with lo == hi, and fixed columns
    eq_rows = np.isfinite(std.lo) & (std.lo == std.hi)
    fixed = np.isfinite(lb) & (lb == ub)
    blocks_A, blocks_b, cones = [], [], []

    def push(A, b, cone):
        if A.shape[0]:
            blocks_A.append(sp.csr_array(A))
            blocks_b.append(np.asarray(b, dtype=float))
            cones.append(cone(A.shape[0]))

    push(sp.vstack([std.A[eq_rows], eye[fixed]]), np.concatenate([std.lo[eq_rows], lb[fixed]]),
         clarabel.ZeroConeT)
    hi_rows = np.isfinite(std.hi) & ~eq_rows
    lo_rows = np.isfinite(std.lo) & ~eq_rows
    ub_cols = np.isfinite(ub) & ~fixed
    lb_cols = np.isfinite(lb) & ~fixed
    push(sp.vstack([std.A[hi_rows], -std.A[lo_rows], eye[ub_cols], -eye[lb_cols]]),
         np.concatenate([std.hi[hi_rows], -std.lo[lo_rows], ub[ub_cols], -lb[lb_cols]]),
         clarabel.NonnegativeConeT)
    if std.cones:  # s = G x + h in each second-order cone (rotated ones converted)
        G, h, sizes = std.soc_stack()
        blocks_A.append(-G)
        blocks_b.append(h)
        cones += [clarabel.SecondOrderConeT(k) for k in sizes]
    if blocks_A:
        A = sp.csc_matrix(sp.vstack(blocks_A))
        b = np.concatenate(blocks_b)
    else:
        A, b = sp.csc_matrix((0, n)), np.zeros(0)
    ans = solve_conic(sp.csc_matrix(sp.triu(P)), p, A, b, cones, tol=1e-9)
    if ans.status == "optimal":
        x = np.clip(ans.x, lb, ub)
        return RelaxationSolution("optimal", x, std.objective(x))
    return RelaxationSolution(ans.status, None, {"infeasible": np.inf, "unbounded": -np.inf}.get(
        ans.status, np.nan))
