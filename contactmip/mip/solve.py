"""One entry point for every back-end: ``solve(model, backend=None, time_limit=, gap=, warm_start=,
threads=)``; ``backend=None`` picks the default for the model's problem class."""
from __future__ import annotations

import importlib
import math
import numbers
import time

import numpy as np

from .errors import BackendUnavailable, SolveOptionError, UnknownBackendError
from .model import TIGHTEN, Model
from .standard import StandardForm
from .result import Result
from .warmstart import prepare

BACKENDS = {
    "scip": "contactmip.mip.backends.scip",
    "gurobi": "contactmip.mip.backends.gurobi",
    "bnb": "contactmip.mip.backends.bnb",
}
AUTO = (None, "auto", "default")  # each means "the default back-end for the model's class"
# the default back-end per problem class, measured on held-out instances (docs/tuning.md,
# "mip back-end defaults"); every other class gets DEFAULT_BACKEND
CLASS_BACKENDS = {"miqp": "bnb"}
DEFAULT_BACKEND = "scip"


def clock_settings(backend: str, clock: str) -> dict:
    """The ``settings`` that make ``backend``'s time limit count ``clock``: "wall" seconds, or
    "cpu" seconds of this process (SCIP's timing/clocktype 1, bnb's ``Settings.clock``)."""
    if clock not in ("wall", "cpu"):
        raise SolveOptionError(f"clock must be 'wall' or 'cpu', not {clock!r}")
    if clock == "wall":
        return {}
    if backend == "scip":
        return {"params": {"timing/clocktype": 1}}
    if backend == "bnb":
        return {"clock": "cpu"}
    raise SolveOptionError(f"clock 'cpu' needs the scip or bnb back-end; {backend!r} limits "
                           f"wall-clock time only")


def backend_available(name: str) -> bool:
    try:
        return importlib.import_module(BACKENDS[name]).available()
    except (ImportError, KeyError):
        return False


def problem_class(std: StandardForm) -> str:
    """The class its builder gave the model (contact, uav, footstep), or for a generic one (e.g.
    read from a file) its structure: "conic" with cones, "miqp" for a quadratic cost over
    integer and continuous columns with linear rows, "generic" otherwise (e.g. a MILP)."""
    if std.problem_class != "generic":
        return std.problem_class
    if std.cones:
        return "conic"
    if std.integer.any() and std.F.nnz and (std.w > 0).any():
        return "miqp"
    return "generic"


def default_backend(std: StandardForm) -> str:
    """The back-end ``solve(std, backend=None)`` uses (bnb only for models without cones)."""
    name = CLASS_BACKENDS.get(problem_class(std), DEFAULT_BACKEND)
    return DEFAULT_BACKEND if name == "bnb" and std.cones else name


def check_options(backend, time_limit, gap, threads, tighten, settings) -> float | None:
    """Raise SolveOptionError (UnknownBackendError) naming the first bad option; returns the
    time limit (None for no limit: None or +inf)."""
    if backend not in AUTO and backend not in BACKENDS:
        raise UnknownBackendError(f"unknown back-end {backend!r}; choose from {sorted(BACKENDS)} "
                                  f"or None for the default of the model's class")

    def real(v):
        return isinstance(v, numbers.Real) and not isinstance(v, bool)
    if not real(gap) or not math.isfinite(gap) or gap < 0:
        raise SolveOptionError(f"gap must be a finite number >= 0 (a relative gap, 0.01 = 1 %), "
                               f"not {gap!r}")
    if time_limit is not None:
        if not real(time_limit) or math.isnan(time_limit) or time_limit <= 0:
            raise SolveOptionError(f"time_limit must be a number of seconds > 0 (or None for no "
                                   f"limit), not {time_limit!r}")
        time_limit = None if math.isinf(time_limit) else float(time_limit)
    if not isinstance(threads, numbers.Integral) or isinstance(threads, bool) or threads < 1:
        raise SolveOptionError(f"threads must be an integer >= 1, not {threads!r}")
    if tighten not in TIGHTEN:
        raise SolveOptionError(f"tighten must be one of {list(TIGHTEN)}, not {tighten!r}")
    if settings is not None and not isinstance(settings, dict):
        raise SolveOptionError(f"settings must be a dict of back-end options, not "
                               f"{type(settings).__name__}")
    return time_limit


def solve(model: Model | StandardForm, backend: str | None = None, *,
          time_limit: float | None = None, gap: float = 1e-4, warm_start=None, threads: int = 1,
          tighten: str = "none", settings: dict | None = None, verbose: bool = False) -> Result:
    """Solve to a relative ``gap`` or until ``time_limit`` seconds; always returns a Result.

    ``status`` is "optimal" once the requested gap is proven; a time limit returns the best
    incumbent (``objective``, its cost recomputed from the model) and proven ``bound`` with
    status "time_limit". ``warm_start`` is a full vector, a previous Result, or ``{Var:
    values}``; ``tighten`` (``TIGHTEN``: "none", "propagate", "lp", "probe") tightens bounds
    before big-M is computed (so it needs a Model, not a compiled StandardForm). ``settings`` override the back-end's
    preset for the model's problem class. ``backend=None`` (or "auto") is
    ``default_backend``; when that is bnb and bnb refuses the model (e.g. a cost not strictly
    convex where it is quadratic), DEFAULT_BACKEND solves it. Bad options raise
    SolveOptionError before any work.
    """
    t0 = time.perf_counter()
    time_limit = check_options(backend, time_limit, gap, threads, tighten, settings)
    if isinstance(model, Model):
        std = model.compile(tighten)
    elif isinstance(model, StandardForm):
        if tighten != "none":
            raise SolveOptionError(
                f"tighten={tighten!r} needs a Model: a StandardForm is already compiled (big-M "
                f"is computed from the bounds when compiling); use Model.compile(tighten)")
        std = model
    else:
        raise SolveOptionError(f"solve takes a Model or a StandardForm, not {type(model).__name__}")
    name = default_backend(std) if backend in AUTO else backend
    if std.bigm is not None and std.bigm.infeasible:
        return Result(status="infeasible", objective=np.inf, bound=np.inf,
                      time=time.perf_counter() - t0, backend=name, std=std,
                      message=f"presolve ({std.bigm.tighten}) proved it: {std.bigm.infeasible}")
    try:
        result, ws = _run(name, std, time_limit, gap, warm_start, threads, settings, verbose)
    except BackendUnavailable as err:
        if backend not in AUTO or name == DEFAULT_BACKEND:
            raise
        result, ws = _run(DEFAULT_BACKEND, std, time_limit, gap, warm_start, threads, settings,
                          verbose)
        result.stats["default_refused"] = f"{name}: {err}"
    result.std = std
    if result.x is not None:  # the true cost of the returned point; the claim stays beside it
        result.backend_objective = result.objective
        result.objective = std.objective(result.x)
    if ws is not None:
        result.warm_start = _warm_start_outcome(ws, result)
    result.time = time.perf_counter() - t0
    result.settings.setdefault("tighten", std.bigm.tighten if std.bigm else "none")
    result.settings["problem_class"] = problem_class(std)
    return result


def _run(name, std, time_limit, gap, warm_start, threads, settings, verbose) -> Result:
    try:
        module = importlib.import_module(BACKENDS[name])
    except ImportError as err:
        raise BackendUnavailable(f"back-end {name!r} is not installed: {err}") from err
    ws = prepare(std, warm_start, complete=name != "bnb")   # bnb completes it by a node QP
    result = module.solve(std, time_limit=time_limit, gap=gap, warm_start=ws, threads=threads,
                          settings=settings or {}, verbose=verbose)
    return result, ws


def _warm_start_outcome(ws, result: Result) -> str:
    cost = ws.objective if ws.feasible else np.inf
    if not ws.complete:   # bnb completes one that gives every integer and reports its cost
        cost = result.stats.get("warm_start_cost", np.nan)
        if np.isnan(cost):
            return "partial"
    if not np.isfinite(cost):
        return "infeasible"
    if result.x is None:
        return "rejected"
    # accepted: the solver kept it or found better (its incumbent is at most the start's cost)
    return "accepted" if result.objective <= cost + 1e-6 * max(1.0, abs(cost)) else "rejected"
