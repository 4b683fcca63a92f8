"""Solve a footstep problem to a requested gap (default 0.1 %, thesis 2.3) and return a Plan."""
from __future__ import annotations

import time

import numpy as np

from contactmip.mip import Result, solve
from contactmip.mip.solve import DEFAULT_BACKEND

from .errors import FootstepInfeasible, FootstepProblemError, FootstepSolveError
from .formulation import FootstepModel, FormulationOptions, build_model
from .heuristic import rounding_start, standing_still, steps_start
from .plan import Footstep, Plan
from .problem import FootstepProblem

DEFAULT_GAP = 1e-3


def extract_plan(fm: FootstepModel, x: np.ndarray) -> list[Footstep]:
    """Steps of a solution with the trimmed ones removed (thesis 2.2.3).

    Trim to initial: drop the trimmed steps and list the current feet so that feet alternate.
    Trim to final: keep the used steps and the first two of the trailing copies of the final
    poses.
    """
    pb, N = fm.problem, fm.n_steps
    f = x[fm.f.idx]
    t = np.round(x[fm.t.idx]).astype(bool)
    H = x[fm.H.idx]
    region = [None, None] + [int(np.argmax(H[:, k])) if not t[k] else None for k in range(N)]
    for j in (0, 1):
        region[j] = next((i for i, r in enumerate(pb.regions) if r.contains(f[j], 1e-6)), None)
    if pb.robot.trim_to == "initial":
        used = [j for j in range(2, N + 2) if not t[j - 2]]
        head = [0, 1] if not used or used[0] % 2 == 0 else [1, 0]
        order = head + used
    else:
        trimmed = np.flatnonzero(t)
        j0 = int(trimmed[0]) + 2 if trimmed.size else N
        order = list(range(j0)) + [j0, j0 + 1]
        for j in (j0, j0 + 1):  # copies of the final poses take the final steps' regions
            if region[j] is None:
                region[j] = region[N + 1] if (N + 1 - j) % 2 == 0 else region[N]
    return [Footstep(pb.foot_of(j), f[j].copy(), region[j]) for j in order]


def plan_footsteps(problem: FootstepProblem, backend: str = "default", *, gap: float = DEFAULT_GAP,
                   time_limit: float | None = None, options: FormulationOptions | None = None,
                   warm_start="auto", settings: dict | None = None, tighten: str = "none",
                   threads: int = 1) -> Plan:
    """Solve the MIQCQP of thesis 2.2.4 for ``problem``.

    ``warm_start``: "heuristic" (rounding of the relaxation, :mod:`.heuristic`), "auto" (the
    default: the rounding heuristic except for SCIP; docs/tuning.md, "footstep planner"), None,
    a list of :class:`Footstep` to place last (a previous receding-horizon plan shifted), or
    anything :func:`contactmip.mip.solve` takes.
    Raises :class:`FootstepInfeasible` when the solver proves infeasibility and
    :class:`FootstepSolveError` when it stops without a plan.
    """
    if isinstance(gap, bool) or not (np.isfinite(gap) and 0 <= gap < 1):
        raise FootstepProblemError(f"gap must be a relative gap in [0, 1), got {gap!r}")
    if time_limit is not None and not (np.isfinite(time_limit) and 0 < time_limit <= 1e9):
        raise FootstepProblemError(f"time_limit must be seconds in (0, 1e9] or None, "
                                   f"got {time_limit!r}")
    # plan in the frame of the start feet: poses far from the origin (4e8 m) otherwise leave
    # the solvers a step of 0.3 m in the 9th digit; the shift is exact and undone after
    origin = np.r_[0.5 * (problem.start_right[:3] + problem.start_left[:3]), 0.0]
    if _is_steps(warm_start):
        warm_start = [Footstep(s.foot, s.pose - origin, s.region) for s in warm_start]
    asked = {"gap": gap, "time_limit": time_limit, "tighten": tighten, "threads": threads,
             "warm_start": _label(warm_start), "backend_settings": dict(settings or {})}
    plan = _plan(problem.translated(-origin[:3]), backend, gap, time_limit, options, warm_start,
                 settings, tighten, threads)
    plan.settings = asked
    plan.steps = [Footstep(s.foot, s.pose + origin, s.region) for s in plan.steps]
    plan.problem = problem
    return plan


def _plan(problem, backend, gap, time_limit, options, warm_start, settings, tighten,
          threads) -> Plan:
    if isinstance(warm_start, str) and warm_start == "auto":
        warm_start = None if (DEFAULT_BACKEND if backend == "default" else backend) == "scip" \
            else "heuristic"
    t0 = time.perf_counter()
    fm = build_model(problem, options)
    std = fm.model.compile(tighten)
    t_build = time.perf_counter() - t0
    stats = {"build_time": t_build, "n_vars": std.n, "n_rows": std.m, "n_cones": len(std.cones),
             "n_binaries": int(std.integer.sum())}
    ws = warm_start
    if isinstance(warm_start, str) and warm_start == "heuristic":
        t1 = time.perf_counter()
        h = rounding_start(fm, std)
        stats["heuristic_time"] = time.perf_counter() - t1
        stats["heuristic_objective"] = None if h is None else h.objective + fm.cost_offset
        ws = None if h is None else h.x
    elif _is_steps(warm_start):
        ws = steps_start(fm, warm_start)
        stats["warm_start_from"] = "steps" if ws is not None else "none (steps did not fit)"
    result = solve(std, backend, time_limit=time_limit, gap=gap, warm_start=ws, settings=settings,
                   threads=threads)
    stats["warm_start"] = result.warm_start
    return plan_from_result(fm, result, time.perf_counter() - t0, stats, std)


def _label(warm_start) -> str:
    """The warm start asked for, as JSON: its name, "steps", "given" or "none"."""
    if warm_start is None:
        return "none"
    if isinstance(warm_start, str):
        return warm_start
    return "steps" if _is_steps(warm_start) else "given"


def _is_steps(warm_start) -> bool:
    return isinstance(warm_start, (list, tuple)) and bool(warm_start) \
        and isinstance(warm_start[0], Footstep)


def plan_from_result(fm: FootstepModel, result: Result, elapsed: float, stats: dict,
                     std=None) -> Plan:
    """The Plan of a solver result; an infeasibility claim is first checked against standing
    still (every step trimmed), which the compiled model ``std`` must then reject too."""
    pb = fm.problem
    if result.status == "infeasible":
        witness = standing_still(fm, std) if std is not None else None
        if witness is not None:
            raise FootstepSolveError(
                f"{result.backend} reported the problem infeasible ({result.message}), but "
                f"standing still is a feasible plan (cost {witness.objective + fm.cost_offset:.6g}):"
                f" the solver failed on this problem's numbers")
        why = ("the goal is unreachable within the tolerance in " if pb.goal_tolerance else
               "no plan satisfies the step limits in ") + f"{pb.n_steps} steps"
        raise FootstepInfeasible(f"{why}: proved infeasible by {result.backend} ({result.message})")
    if result.x is None:
        raise FootstepSolveError(f"{result.backend} stopped ({result.status}: {result.message}) "
                                 f"without a plan after {result.time:.2f} s")
    first = next((t for t, _, up in result.trace if np.isfinite(up)), None)
    stats = {**stats, "solver_time": result.time,
             "backend_build_time": result.stats.get("build_time"),
             "backend_solve_time": result.stats.get("solve_time"),
             "first_incumbent_time": first}
    return Plan(steps=extract_plan(fm, result.x), status=result.status,
                objective=result.objective + fm.cost_offset, bound=result.bound + fm.cost_offset,
                time=elapsed, nodes=result.nodes, message=result.message, backend=result.backend,
                problem=pb, stats=stats)
