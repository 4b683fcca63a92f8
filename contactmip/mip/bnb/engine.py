"""The node QP engines' common answer and DAQP's constraint-state bits (which the sparse engine
reads too), and DAQP (Arnstrom, Bemporad & Axehill 2022) as an engine: dense, one workspace per
node solver, warm-started from its own working set."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BackendUnavailable

ACTIVE, LOWER, IMMUTABLE = 1, 2, 4  # DAQP constraint-state bits
EQUALITY = ACTIVE | IMMUTABLE
# DAQP's answer when its equalities (rows with lo == hi, and every column with lb == ub, which
# it marks itself) are linearly dependent, e.g. "exactly one region" with all its binaries fixed
OVERDETERMINED = -6
WIDTH = 1e-9  # such columns are given this width (> DAQP's zero_tol 1e-11) and solved again


def widened(bl: np.ndarray, bu: np.ndarray, n: int):
    """Column boxes with lb == ub opened to WIDTH, so DAQP treats them as inequalities it may
    drop from its working set; the node's dual bound is still taken on the true box."""
    pinned = np.flatnonzero(bu[:n] - bl[:n] < WIDTH)
    bl, bu = bl.copy(), bu.copy()
    bl[pinned] -= WIDTH / 2
    bu[pinned] += WIDTH / 2
    return bl, bu


@dataclass
class QPAnswer:
    """What a QP engine claims: flag 1 optimal, -1 infeasible, anything else a failure."""

    flag: int
    x: np.ndarray | None
    lam: np.ndarray | None  # n bound multipliers then m row multipliers
    iterations: int
    ray: np.ndarray | None = None  # with flag -1: the engine's row multipliers of a Farkas ray


class DaqpEngine:
    """DAQP on one workspace; bounds and the warm-start active set change per node."""

    def __init__(self, H: np.ndarray, f: np.ndarray, A: np.ndarray, bl: np.ndarray,
                 bu: np.ndarray, sense: np.ndarray, settings: dict | None = None):
        import daqp

        self.model = daqp.Model()
        self.n = H.shape[0]
        self._row_sense = sense[self.n:].copy()  # equalities of the rows, for _opened
        flag, _ = self.model.setup(H, f, A, bu, bl, sense)
        if flag == OVERDETERMINED:
            bl, bu = widened(bl, bu, self.n)
            flag, _ = self.model.setup(H, f, A, bu, bl, self._opened(sense))
        if flag < 0:
            raise BackendUnavailable(f"bnb: DAQP setup failed (flag {flag})")
        s = self.model.settings
        s["eq_reduction"] = 1  # docs/tuning.md, "bnb node QP engines"
        s["sing_tol"] = 1e-12  # degenerate nodes (parallel gap rows) are solved, not refused
        s.update(settings or {})
        self.model.settings = s
        self.default_iterations = self.iterations = int(s["iter_limit"])
        self._new_rows = None  # rows set since the last solve

    def _opened(self, sense: np.ndarray | None) -> np.ndarray:
        """The constraint states to go with widened boxes: the columns' equality marks (or,
        without a sense, all column states) dropped, the rows' equalities kept."""
        cols = np.zeros(self.n, dtype=np.int32) if sense is None else \
            np.where((sense[:self.n] & IMMUTABLE) != 0, 0, sense[:self.n]).astype(np.int32)
        return np.concatenate([cols, self._row_sense])

    def set_rows(self, A: np.ndarray) -> None:
        """A new row matrix of the same shape, handed to DAQP with the next solve's data (one
        update call per tick); DAQP keeps its working set as the warm start."""
        self._new_rows = A

    def limit_iterations(self, k: int) -> None:
        """Cap the next solves at ``k`` iterations (DAQP answers "not optimal" when it is hit)."""
        k = int(min(max(k, 1), self.default_iterations))
        if k != self.iterations:
            s = self.model.settings
            s["iter_limit"] = k
            self.model.settings = s
            self.iterations = k

    def solve(self, f: np.ndarray, bl: np.ndarray, bu: np.ndarray,
              sense: np.ndarray | None) -> QPAnswer:
        """``sense=None`` keeps the working set (and its factorisation) of the previous solve;
        passing a sense array refactors it from scratch (dearer than a typical solve)."""
        data = {"f": f, "bupper": bu, "blower": bl}
        if sense is not None:
            data["sense"] = sense
        if self._new_rows is not None:
            data["A"], self._new_rows = self._new_rows, None
        flag = self.model.update(**data)
        if flag == OVERDETERMINED:  # dependent equalities: the fixed columns opened to WIDTH
            bl, bu = widened(bl, bu, self.n)
            flag = self.model.update(bupper=bu, blower=bl, sense=self._opened(sense))
        if flag is not None and flag < 0:
            raise BackendUnavailable(f"bnb: DAQP update failed (flag {flag})")
        x, _, flag, info = self.model.solve()
        return QPAnswer(int(flag), np.array(x), np.array(info["lam"]), int(info["iterations"]))
