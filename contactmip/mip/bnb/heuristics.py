"""Primal heuristics for contact MIQPs: rounding plus QP repair, the warm-start neighbourhood
(integers that agree between the incumbent and the relaxation stay fixed), and shifting a
previous binary plan by one step for receding-horizon sequences."""
from __future__ import annotations

import numpy as np

from ..kernels import csr_parts
from ..standard import StandardForm
from .kernels import verified_cost
from .nodeqp import NodeSolver


def verified(std: StandardForm, x: np.ndarray, tol: float = 1e-6,
             abs_tol: float = np.inf) -> float | None:
    """Cost of ``x`` if it satisfies the model (independent residual check: violations at most
    ``tol`` relative to the point's size and at most ``abs_tol``), else None."""
    if std.cones:
        ok = std.satisfied(x, tol) and (abs_tol == np.inf or
                                        max(std.residuals(x).values()) <= abs_tol)
        return std.objective(x) if ok else None
    # the same test, compiled (no cones: every node's case)
    cost = verified_cost(*csr_parts(std.A), std.lo, std.hi, std.lb, std.ub, std.integer,
                         *csr_parts(std.F), std.g, std.w, std.q, float(std.c0),
                         np.asarray(x, dtype=float), tol, float(abs_tol))
    return None if np.isnan(cost) else float(cost)


def round_and_repair(std: StandardForm, solver: NodeSolver, x: np.ndarray, lb: np.ndarray,
                     ub: np.ndarray, sense: np.ndarray | None, abs_tol: float = np.inf,
                     cutoff: float = -np.inf):
    """Round the integer columns of ``x``, fix them, re-solve the continuous QP; returns a
    verified (point, cost) or None. ``cutoff``: the incumbent's cost (a QP whose bound reaches
    it cannot improve on it, and may stop there)."""
    ints = std.integer
    xi = np.clip(np.round(x[ints]), lb[ints], ub[ints])
    lbf, ubf = lb.copy(), ub.copy()
    lbf[ints] = ubf[ints] = xi
    sol = solver.solve(lbf, ubf, sense, center=x, cutoff=cutoff)
    if sol.status != "optimal":
        return None
    y = sol.x.copy()
    y[ints] = xi
    cost = verified(std, y, abs_tol=abs_tol)
    return None if cost is None else (y, cost)


def neighbourhood(incumbent_int: np.ndarray, relax_int: np.ndarray, tol: float = 0.1) -> np.ndarray:
    """Mask of integer columns where the relaxation agrees with the incumbent (to fix them)."""
    return np.abs(relax_int - incumbent_int) <= tol


def shift_plan(values: np.ndarray, steps: int = 1) -> np.ndarray:
    """A (horizon, k) binary plan advanced by ``steps``: drop the first rows, repeat the last."""
    values = np.asarray(values)
    if steps <= 0 or values.shape[0] == 0:
        return values.copy()
    steps = min(steps, values.shape[0])
    tail = np.repeat(values[-1:], steps, axis=0)
    return np.concatenate([values[steps:], tail], axis=0)
