"""Re-solving one MIQP structure with new column bounds, or new row values of the same shape --
the online controller's tick (its one-step MIQP re-linearised at the new state), or the next
problem of a receding-horizon sequence -- without rebuilding anything: the node QP engine's
workspace (updated in place, its working set the warm start), the Cholesky factor of the cost,
the propagator's structure, pseudo-costs and the previous solution are kept."""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..errors import ModelError
from ..standard import StandardForm
from ..result import Result
from ..warmstart import prepare
from .search import Search, Settings

# a tick re-solves from the previous answer: a short presolve and no strong branching, node
# propagation or neighbourhood search, DAQP nodes (docs/tuning.md, "bnb Session defaults")
SESSION_DEFAULTS = {"presolve": True, "presolve_rounds": 3, "propagate": 0,
                    "neighbourhood_nodes": 0, "strong_candidates": 0, "qp_engine": "daqp"}


def _cost_and_integers(std: StandardForm) -> tuple:
    """What a tick's model must share with the compiled one, as arrays, and as one byte string
    (a tick compares the strings first: one comparison instead of seven array tests)."""
    arrays = (std.integer, std.F.data, std.F.indices, std.F.indptr, std.g, std.w, std.q)
    key = (std.n, std.m, std.F.shape, std.F.nnz, std.c0, b"".join(a.tobytes() for a in arrays))
    return arrays, key


class Session:
    """``Session(std).solve(lb=, ub=)``: the same rows and cost, new bounds each call. The new
    bounds must lie inside the compiled model's (its big-M rows were derived from them).
    ``Session(std).solve(std=new)``: a model compiled from the same builder at a new state
    (same columns, integers, cost and row shape; rows, sides, bounds and big-M may differ).

    ``warm_start``: what ``solve(std, "bnb", warm_start=...)`` accepts, handled the same way
    before the root (a feasible point offered as the incumbent, an infeasible one's integers
    repaired, a partial one completed), or None to re-use the previous call's solution as a
    full start. Pseudo-costs carry over between calls.
    """

    def __init__(self, std: StandardForm, settings: dict | None = None):
        self.std = std
        self.settings = Settings.from_dict({**SESSION_DEFAULTS, **(settings or {})})
        self.search = Search(std, self.settings)
        self.previous: np.ndarray | None = None
        self._arrays, self._key = _cost_and_integers(std)

    def _rebind(self, std: StandardForm) -> None:
        arrays, key = _cost_and_integers(std)
        if key != self._key:  # bytes differ; the values may still be equal (-0.0 and 0.0)
            old, old_key = self._arrays, self._key
            same = key[:5] == old_key[:5] and all(np.array_equal(a, b) for a, b in zip(arrays, old))
            if not same:
                raise ModelError("Session.solve(std=...): the new model must have the compiled "
                                 "model's columns, integers, cost and row count")
        if not self.search.rebind(std):  # the node solver could not be updated in place
            pc = self.search.pc
            self.search = Search(std, self.settings)
            self.search.pc = pc
        self.std = std

    def solve(self, lb: np.ndarray | None = None, ub: np.ndarray | None = None, *,
              std: StandardForm | None = None, time_limit: float | None = None,
              gap: float = 1e-4, warm_start: np.ndarray | None = None,
              mode_starts: list | None = None) -> Result:
        """``mode_starts``: integer assignments (one value per integer column, in column
        order), each completed by a node QP with them fixed and offered as an incumbent, after
        ``warm_start``."""
        t0 = time.perf_counter()
        if std is not None:
            self._rebind(std)
        lb = self.std.lb if lb is None else np.asarray(lb, dtype=float)
        ub = self.std.ub if ub is None else np.asarray(ub, dtype=float)
        if (lb is not self.std.lb or ub is not self.std.ub) and (
                lb.shape != self.std.lb.shape or ub.shape != self.std.ub.shape or
                (lb < self.std.lb).any() or (ub > self.std.ub).any()):
            raise ModelError("Session.solve: bounds must have the model's size and lie inside the "
                             "compiled bounds (big-M was computed from them)")
        start = self.previous if warm_start is None else warm_start
        box = self.std if lb is self.std.lb and ub is self.std.ub else replace(self.std, lb=lb, ub=ub)
        ws = prepare(box, start, complete=False)      # the search completes a partial one
        out = self.search.run(time_limit, gap, ws, lb, ub, mode_starts)
        if out.x is not None:
            self.previous = out.x
        return Result(status=out.status, x=out.x, objective=out.objective, bound=out.bound,
                      time=time.perf_counter() - t0, nodes=out.nodes, backend="bnb",
                      std=self.search.std, message=out.message, stats=out.stats, trace=out.trace)
