"""The branch and bound's root presolve (model-level tightening before big-M is
:mod:`contactmip.mip.tighten`): bound propagation over all rows (big-M rows included),
which also fixes binaries implied by the bounds, and fixing of dead integer columns (cost-free
columns whose every row is redundant over the box, e.g. complementarity pairs that cannot
switch)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels import presolve_box
from ..standard import StandardForm
from ..tighten import InfeasibleBounds, Propagator


@dataclass
class Presolved:
    lb: np.ndarray
    ub: np.ndarray
    fixed_by_bounds: int  # integer columns fixed by propagation
    dead: int  # integer columns fixed because nothing depends on them


def presolve(std: StandardForm, lb: np.ndarray, ub: np.ndarray, prop: Propagator,
             cost_free: np.ndarray, rounds: int = 20, tol: float = 1e-9) -> Presolved:
    """Tightened column bounds ``lb, ub`` of ``std``; raises tighten.InfeasibleBounds when the
    rows are infeasible. ``prop``: the propagator of ``std``'s rows; ``cost_free``: columns
    that appear nowhere in the cost. Dead: an integer column free of cost whose every row is
    redundant over the whole box is fixed at its lower bound."""
    lb, ub, fixed, dead, j = presolve_box(prop.indptr, prop.indices, prop.data, prop.lo, prop.hi,
                                          np.asarray(lb, float), np.asarray(ub, float),
                                          np.asarray(std.integer, bool), cost_free, int(rounds),
                                          float(tol))
    if j >= 0:
        raise InfeasibleBounds.crossed(j, lb, ub)
    return Presolved(lb, ub, int(fixed), int(dead))
