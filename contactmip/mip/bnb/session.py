"""Re-solving one MIQP structure with new column bounds -- the online controller's tick, or the
next problem of a receding-horizon sequence -- without rebuilding anything: the DAQP workspace,
the Cholesky factor, HiGHS models, pseudo-costs and the previous solution are kept."""
from __future__ import annotations

import time

import numpy as np

from ..errors import ModelError
from ..model import StandardForm
from ..result import Result
from .search import Search, Settings

SESSION_DEFAULTS = {"presolve": False, "propagate": 0, "neighbourhood_nodes": 0, "strong_candidates": 0}


class Session:
    """``Session(std).solve(lb=, ub=)``: the same rows and cost, new bounds each call. The new
    bounds must lie inside the compiled model's (its big-M rows were derived from them).

    ``warm_start``: a full point (its integers are repaired against the new bounds), or None to
    re-use the previous call's solution the same way. Pseudo-costs carry over between calls.
    """

    def __init__(self, std: StandardForm, settings: dict | None = None):
        self.std = std
        self.search = Search(std, Settings.from_dict({**SESSION_DEFAULTS, **(settings or {})}))
        self.previous: np.ndarray | None = None

    def solve(self, lb: np.ndarray | None = None, ub: np.ndarray | None = None, *,
              time_limit: float | None = None, gap: float = 1e-4,
              warm_start: np.ndarray | None = None) -> Result:
        t0 = time.perf_counter()
        lb = self.std.lb if lb is None else np.asarray(lb, dtype=float)
        ub = self.std.ub if ub is None else np.asarray(ub, dtype=float)
        if lb.shape != self.std.lb.shape or ub.shape != self.std.ub.shape or \
                (lb < self.std.lb).any() or (ub > self.std.ub).any():
            raise ModelError("Session.solve: bounds must have the model's size and lie inside the "
                             "compiled bounds (big-M was computed from them)")
        start = self.previous if warm_start is None else np.asarray(warm_start, dtype=float)
        out = self.search.run(time_limit, gap, None, lb, ub, start=start)
        if out.x is not None:
            self.previous = out.x
        return Result(out.status, out.x, out.objective, out.bound, time.perf_counter() - t0,
                      out.nodes, "bnb", std=self.search.std, message=out.message,
                      settings={"stats": out.stats}, trace=out.trace)
