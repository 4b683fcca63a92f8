"""Root presolve for branch and bound: bound propagation over all rows (big-M rows included),
which also fixes binaries implied by the bounds, and fixing of dead integer columns (cost-free
columns whose every row is redundant over the box, e.g. complementarity pairs that cannot
switch)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels import live_rows_per_column
from ..model import StandardForm
from ..presolve import Propagator


@dataclass
class Presolved:
    lb: np.ndarray
    ub: np.ndarray
    fixed_by_bounds: int  # integer columns fixed by propagation
    dead: int  # integer columns fixed because nothing depends on them


def presolve(std: StandardForm, lb: np.ndarray, ub: np.ndarray, prop: Propagator,
             touched: np.ndarray, rounds: int = 20, tol: float = 1e-9) -> Presolved:
    """Tightened column bounds ``lb, ub`` of ``std``; raises presolve.InfeasibleBounds when the
    rows are infeasible. ``prop``: the propagator of ``std``'s rows; ``touched``: columns that
    appear in the cost."""
    ints = std.integer
    free0 = ints & (lb < ub)
    lb, ub = prop(lb, ub, ints, rounds)
    fixed_bounds = int(np.count_nonzero(free0 & (lb == ub)))
    # dead: every row through the column is redundant over the whole box
    live = live_rows_per_column(prop.indptr, prop.indices, prop.data, prop.lo, prop.hi, lb, ub, tol)
    dead = ints & (lb < ub) & (live == 0) & ~touched & (std.q == 0)
    # a dead column with only redundant rows: each row is satisfied at any value, so fix at lb
    ub = np.where(dead, lb, ub)
    return Presolved(lb, ub, fixed_bounds, int(np.count_nonzero(dead)))
