"""The result every back-end returns (a :class:`contactmip.outcome.Outcome`) and its independent
re-check against the compiled model."""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from contactmip.outcome import Check, Outcome, Report

from .expr import Affine, Var
from .standard import StandardForm


@dataclass(kw_only=True)
class Result(Outcome):
    """A solve's account; a time limit is a normal result with its incumbent and bound.

    ``objective`` is the incumbent's cost recomputed from the model (an upper bound),
    ``backend_objective`` the cost the back-end claimed for it, ``bound`` a proven lower bound.
    ``settings`` are the inputs the back-end ran with (its preset and overrides, tightening,
    problem class); ``stats`` what the run measured (timings, counts).
    """

    x: np.ndarray | None = None
    backend: str = ""
    std: StandardForm | None = field(default=None, repr=False)
    warm_start: str = "none"  # none | accepted | rejected | partial | infeasible
    settings: dict = field(default_factory=dict)
    trace: list[tuple[float, float, float]] = field(default_factory=list)  # (t, bound, objective)
    backend_objective: float | None = None  # None: the back-end's claim is ``objective``

    def __post_init__(self):
        super().__post_init__()
        if self.backend_objective is None:
            self.backend_objective = self.objective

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

    def check(self, tol: float = 1e-5) -> Report:
        """Re-check the incumbent against the model it came from, independently of the solver:
        the worst residual of each row kind (rows, bounds, integrality, cones), the cost
        recomputed against the back-end's claim (``backend_objective``), and bound <= cost."""
        cost, checks = self.objective, []
        if self.x is not None and self.std is not None:
            cost = self.std.objective(self.x)
            checks += [Check(kind, bool(v <= tol), float(v), tol)
                       for kind, v in self.std.residuals(self.x).items()]
            scale = tol * max(1.0, abs(cost))
            checks.append(Check("objective_matches", bool(abs(cost - self.backend_objective) <= scale),
                                float(abs(cost - self.backend_objective)), scale,
                                f"recomputed {cost:.10g}, back-end {self.backend_objective:.10g}"))
        scale = tol * max(1, abs(cost))
        excess = self.bound - cost if np.isfinite(self.bound) and np.isfinite(cost) else None
        checks.append(Check("bound_le_objective", bool(self.bound <= cost + scale),
                            None if excess is None else float(excess), scale))
        return Report(tuple(checks), subject=f"{self.backend or 'mip'} result")

    def summary(self) -> dict:
        """The one-line JSON form: {status, objective, bound, gap, time, nodes, backend,
        warm_start, message}."""
        s = super().summary()
        return {**{k: s[k] for k in ("status", "objective", "bound", "gap", "time", "nodes")},
                "backend": self.backend, "warm_start": self.warm_start, "message": s["message"]}

    def to_json(self) -> str:
        return json.dumps(self.summary())
