"""Root presolve for branch and bound: bound propagation over all rows (big-M rows included),
which also fixes binaries implied by the bounds, and fixing of dead integer columns (cost-free
columns whose every row is redundant over the box, e.g. complementarity pairs that cannot
switch)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import StandardForm, interval_range
from ..presolve import Propagator


@dataclass
class Presolved:
    lb: np.ndarray
    ub: np.ndarray
    fixed_by_bounds: int  # integer columns fixed by propagation
    dead: int  # integer columns fixed because nothing depends on them


def presolve(std: StandardForm, prop: Propagator, touched: np.ndarray, rounds: int = 20,
             tol: float = 1e-9) -> Presolved:
    """Tightened column bounds; raises presolve.InfeasibleBounds when the rows are infeasible.
    ``prop``: the propagator of ``std``'s rows; ``touched``: columns that appear in the cost."""
    ints = std.integer
    free0 = ints & (std.lb < std.ub)
    lb, ub = prop(std.lb, std.ub, ints, rounds)
    fixed_bounds = int((free0 & (lb == ub)).sum())
    # dead: every row through the column is redundant over the whole box
    lo_a, hi_a = interval_range(std.A, 0.0, lb, ub)
    scale = 1.0 + np.abs(np.where(np.isfinite(std.hi), std.hi, 0.0)) + np.abs(np.where(np.isfinite(std.lo), std.lo, 0.0))
    redundant = (lo_a >= std.lo - tol * scale) & (hi_a <= std.hi + tol * scale)
    nonred = np.bincount(prop.c, ~redundant[prop.r], std.n)
    dead = ints & (lb < ub) & (nonred == 0) & ~touched & (std.q == 0)
    # a dead column with only redundant rows: each row is satisfied at any value, so fix at lb
    ub = np.where(dead, lb, ub)
    return Presolved(lb, ub, fixed_bounds, int(dead.sum()))
