"""One entry point for every back-end: ``solve(model, time_limit=, gap=, warm_start=, threads=)``."""
from __future__ import annotations

import importlib
import time

import numpy as np

from .errors import BackendUnavailable, ModelError
from .model import Model, StandardForm
from .result import Result
from .warmstart import prepare

BACKENDS = {
    "scip": "contactmip.mip.backends.scip",
    "gurobi": "contactmip.mip.backends.gurobi",
    "bnb": "contactmip.mip.backends.bnb",
}
# SCIP for every class. bnb wins on bench.bnb's cart-pole states (large velocities; one run:
# 0.123 s median to 1 % against SCIP's 1.49 s frictionless, 0.171 s against 0.964 s with
# friction, 20 instances each), but not on the states LVIS samples, near equilibrium (cart-pole
# with friction, 3 s): on 8 of them bnb proved 1 % on none (3 with Settings(strong_depth=10**6))
# where SCIP proved most, mostly at its root. There the QP relaxation is weak (0.25 against an
# optimum of 31.2 on one) and SCIP's root bound reaches 30.97 with the contact preset's
# separators off, and 31.11 with presolving off too. Switch a class here once bnb wins on all
# of it.
DEFAULT_BACKEND = "scip"


def backend_available(name: str) -> bool:
    try:
        return importlib.import_module(BACKENDS[name]).available()
    except (ImportError, KeyError):
        return False


def solve(model: Model | StandardForm, backend: str = "default", *, time_limit: float | None = None,
          gap: float = 1e-4, warm_start=None, threads: int = 1, tighten: str = "none",
          settings: dict | None = None, verbose: bool = False) -> Result:
    """Solve to a relative ``gap`` or until ``time_limit`` seconds; always returns a Result.

    ``status`` is "optimal" once the requested gap is proven; a time limit returns the best
    incumbent (``objective``) and proven ``bound`` with status "time_limit". ``warm_start`` is a
    full vector, a previous Result, or ``{Var: values}``; ``tighten`` ("none", "propagate",
    "lp") tightens bounds before big-M is computed. ``settings`` override the back-end's preset
    for the model's problem class. ``backend="default"`` is ``DEFAULT_BACKEND``.
    """
    t0 = time.perf_counter()
    if backend != "default" and backend not in BACKENDS:
        raise ModelError(f"unknown back-end {backend!r}; choose from {sorted(BACKENDS)}")
    if gap < 0 or (time_limit is not None and not time_limit > 0):
        raise ModelError("gap must be >= 0 and time_limit > 0")
    std = model.compile(tighten) if isinstance(model, Model) else model
    name = DEFAULT_BACKEND if backend == "default" else backend
    if std.bigm is not None and std.bigm.infeasible:
        return Result("infeasible", None, np.inf, np.inf, time.perf_counter() - t0, 0, name, std,
                      message=f"presolve ({std.bigm.tighten}) proved it: {std.bigm.infeasible}")
    try:
        module = importlib.import_module(BACKENDS[name])
    except ImportError as err:
        raise BackendUnavailable(f"back-end {name!r} is not installed: {err}") from err
    ws = prepare(std, warm_start, complete=name != "bnb")   # bnb completes it by a node QP
    result = module.solve(std, time_limit=time_limit, gap=gap, warm_start=ws, threads=threads,
                          settings=settings or {}, verbose=verbose)
    result.std = std
    if result.x is not None:  # report the true cost of the returned point
        result.objective = std.objective(result.x)
    if ws is not None:
        result.warm_start = _warm_start_outcome(ws, result)
    result.time = time.perf_counter() - t0
    result.settings.setdefault("tighten", std.bigm.tighten if std.bigm else "none")
    return result


def _warm_start_outcome(ws, result: Result) -> str:
    cost = ws.objective if ws.feasible else np.inf
    if not ws.complete:   # bnb completes one that gives every integer and reports its cost
        cost = result.settings.get("stats", {}).get("warm_start_cost", np.nan)
        if np.isnan(cost):
            return "partial"
    if not np.isfinite(cost):
        return "infeasible"
    if result.x is None:
        return "rejected"
    # accepted: the solver kept it or found better (its incumbent is at most the start's cost)
    return "accepted" if result.objective <= cost + 1e-6 * max(1.0, abs(cost)) else "rejected"
