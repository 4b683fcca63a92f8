"""The result every back-end returns, and its independent self-check."""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from .expr import Affine, Var
from .standard import StandardForm

STATUSES = ("optimal", "time_limit", "infeasible", "unbounded", "error")


def relative_gap(objective: float, bound: float) -> float:
    """(objective - bound) / |objective|, as Gurobi reports it; 0 when the two meet."""
    if not (np.isfinite(objective) and np.isfinite(bound)):
        return float("inf")
    diff = objective - bound
    if diff <= 1e-9 * max(1.0, abs(objective)):
        return 0.0
    return float(diff / max(abs(objective), 1e-10))


@dataclass
class Result:
    """Outcome of a solve: a time limit is a normal result with its incumbent and bound.

    ``objective`` is the incumbent's cost recomputed from the model (an upper bound),
    ``backend_objective`` the cost the back-end claimed for it, ``bound`` a proven lower bound.
    """

    status: str
    x: np.ndarray | None
    objective: float
    bound: float
    time: float
    nodes: int
    backend: str
    std: StandardForm | None = field(default=None, repr=False)
    message: str = ""
    warm_start: str = "none"  # none | accepted | rejected | partial | infeasible
    settings: dict = field(default_factory=dict)
    trace: list[tuple[float, float, float]] = field(default_factory=list)  # (t, bound, objective)
    backend_objective: float | None = None  # None: the back-end's claim is ``objective``

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"unknown status {self.status!r}")
        if self.backend_objective is None:
            self.backend_objective = self.objective

    @property
    def gap(self) -> float:
        return relative_gap(self.objective, self.bound)

    @property
    def has_solution(self) -> bool:
        return self.x is not None

    def value(self, var: Var | Affine) -> np.ndarray:
        """Values of a Var (in its shape) or of an affine expression at the incumbent."""
        if self.x is None:
            raise ValueError(f"no solution (status {self.status}): {self.message}")
        if isinstance(var, Var):
            return self.x[var.idx]
        return var.value(self.x)

    def check(self, tol: float = 1e-5) -> dict:
        """Re-check the incumbent against the model it came from, independently of the solver:
        constraint residuals, integrality, the cost recomputed against the back-end's claim
        (``backend_objective``), and bound <= the recomputed cost."""
        cost, report = self.objective, {"ok": True}
        if self.x is not None and self.std is not None:
            cost = self.std.objective(self.x)
            res = self.std.residuals(self.x)
            report.update(res)
            report["objective_recomputed"] = cost
            report["objective_matches"] = bool(
                abs(cost - self.backend_objective) <= tol * max(1.0, abs(cost)))
            report["ok"] = all(v <= tol for v in res.values()) and report["objective_matches"]
        report["bound_le_objective"] = bool(self.bound <= cost + tol * max(1, abs(cost)))
        report["ok"] = bool(report["ok"] and report["bound_le_objective"])
        return report

    def summary(self) -> dict:
        """The one-line JSON form: {status, objective, bound, gap, time, nodes}."""
        def num(v):
            return None if v is None or not np.isfinite(v) else float(v)
        return {"status": self.status, "objective": num(self.objective), "bound": num(self.bound),
                "gap": num(self.gap), "time": round(self.time, 6), "nodes": int(self.nodes),
                "backend": self.backend, "warm_start": self.warm_start, "message": self.message}

    def to_json(self) -> str:
        return json.dumps(self.summary())
