"""Warm starts: a full or partial assignment, completed where possible before a solve.

An assignment is a full vector, a previous :class:`Result`, or ``{Var: values}`` (e.g. only the
binaries, or a simulated trajectory). When it fixes every integer column, the continuous rest is
found by one convex solve, so every back-end receives a complete point it can check; our branch
and bound instead completes it with its own node QP (no separate convex solve).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .convex import solve_relaxation
from .errors import ModelError
from .expr import Var
from .standard import StandardForm


@dataclass
class WarmStart:
    cols: np.ndarray  # columns given
    vals: np.ndarray
    x: np.ndarray | None  # a complete point, when one could be formed
    feasible: bool  # the complete point satisfies the model (to 1e-6)
    objective: float

    @property
    def complete(self) -> bool:
        return self.x is not None


def assignment(std: StandardForm, warm_start) -> tuple[np.ndarray, np.ndarray]:
    """Columns and values of a warm start given in any accepted form."""
    from .result import Result

    if isinstance(warm_start, Result):
        if warm_start.x is None:
            raise ModelError("warm start: that result has no solution")
        warm_start = warm_start.x
    if isinstance(warm_start, dict):
        cols, vals = [], []
        for var, v in warm_start.items():
            if not isinstance(var, Var):
                raise ModelError("warm start dict keys must be Vars of the model")
            v = np.broadcast_to(np.asarray(v, dtype=float), var.shape)
            cols.append(var.idx.reshape(-1))
            vals.append(v.reshape(-1))
        cols = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
        vals = np.concatenate(vals) if vals else np.zeros(0)
    else:
        vals = np.asarray(warm_start, dtype=float).reshape(-1)
        if vals.size != std.n:
            raise ModelError(f"warm start vector has {vals.size} entries, the model {std.n}")
        cols = np.arange(std.n)
    if cols.size and (cols.max() >= std.n or cols.min() < 0):
        raise ModelError("warm start refers to variables outside the model")
    if not np.isfinite(vals).all():
        raise ModelError("warm start has NaN or infinite values")
    return cols, vals


def prepare(std: StandardForm, warm_start, tol: float = 1e-6, complete: bool = True
            ) -> WarmStart | None:
    """Turn a user warm start into a :class:`WarmStart`, completing it if it fixes all integers
    (``complete=False``: left partial, for a back-end that completes it itself)."""
    if warm_start is None:
        return None
    cols, vals = assignment(std, warm_start)
    vals = vals.copy()
    ints = std.integer[cols]
    vals[ints] = np.round(vals[ints])
    given = np.zeros(std.n, dtype=bool)
    given[cols] = True
    x = None
    if given.all():
        x = np.empty(std.n)
        x[cols] = vals
    elif complete and given[std.integer].all():
        return completed(std, WarmStart(cols, vals, None, False, np.inf), tol)
    if x is None:
        return WarmStart(cols, vals, None, False, np.inf)
    # the incumbents' test (scaled by |x|), so a point a back-end returns is accepted back
    return WarmStart(cols, vals, x, std.satisfied(x, tol), std.objective(x))


def completed(std: StandardForm, ws: WarmStart, tol: float = 1e-6) -> WarmStart:
    """A partial warm start that gives every integer, completed by one convex solve (with all
    it gives fixed, then with only the integers fixed)."""
    ints = std.integer[ws.cols]
    for keep in (np.ones(ws.cols.size, dtype=bool), ints):
        sol = solve_relaxation(std, fix=dict(zip(ws.cols[keep].tolist(), ws.vals[keep].tolist())))
        if sol.status == "optimal":
            x = sol.x
            x[std.integer] = np.round(x[std.integer])
            return WarmStart(ws.cols, ws.vals, x, std.satisfied(x, tol), std.objective(x))
    return WarmStart(ws.cols, ws.vals, None, False, np.inf)
