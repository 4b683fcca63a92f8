"""SCIP (pyscipopt) back-end: the open-source default.

SCIP takes a quadratic objective only through an epigraph: one epigraph variable per squared
cost term (``epigraph="per_term"``) or one for the whole sum (``"block"``). Settings are chosen
per problem class (``PRESETS``; measurements in docs/tuning.md, "SCIP presets").
"""
from __future__ import annotations

import time
from contextlib import nullcontext

import numpy as np

from ..standard import StandardForm
from ..quiet import filtered_stderr, silenced_stdout
from ..result import Result

# Per problem class; "heuristics_with_incumbent" is used when a complete feasible warm start is
# given (the start is already a good incumbent).
PRESETS: dict[str, dict] = {
    "generic": {"epigraph": "per_term", "separating": "default", "heuristics": "default",
                "heuristics_with_incumbent": "default", "presolving": "default", "params": {}},
    "contact": {"epigraph": "per_term", "separating": "off", "heuristics": "default",
                "heuristics_with_incumbent": "off", "presolving": "default", "params": {}},
    "footstep": {"epigraph": "per_term", "separating": "off", "heuristics": "fast",
                 "heuristics_with_incumbent": "off", "presolving": "default",
                 "params": {"branching/inference/priority": 100000}},
    "uav": {"epigraph": "per_term", "separating": "fast", "heuristics": "off",
            "heuristics_with_incumbent": "off", "presolving": "default",
            "params": {"branching/pscost/priority": 100000, "misc/usesymmetry": 2}},
}

# SoPlex without GMP, when SCIP asks for a tighter LP tolerance than it supports (harmless)
SOPLEX_NOISE = ("Cannot set feasibility tolerance",)

_STATUS = {"optimal": "optimal", "gaplimit": "optimal", "timelimit": "time_limit",
           "infeasible": "infeasible", "unbounded": "unbounded", "inforunbd": "infeasible",
           "userinterrupt": "time_limit", "nodelimit": "time_limit", "memlimit": "error",
           "sollimit": "time_limit", "stallnodelimit": "time_limit", "totalnodelimit": "time_limit"}


def available() -> bool:
    try:
        import pyscipopt  # noqa: F401
    except ImportError:
        return False
    return True


def settings_for(std: StandardForm, overrides: dict) -> dict:
    preset = dict(PRESETS.get(std.problem_class, PRESETS["generic"]))
    unknown = set(overrides) - set(preset)
    if unknown:
        raise ValueError(f"unknown SCIP settings {sorted(unknown)}; known: {sorted(preset)}")
    preset.update(overrides)
    return preset


def _trace_handler():
    """An event handler recording (time, dual bound, primal bound) whenever either improves."""
    import pyscipopt as ps

    class Trace(ps.Eventhdlr):
        def __init__(self):
            self.points: list[tuple[float, float, float]] = []

        def eventinit(self):
            for ev in (ps.SCIP_EVENTTYPE.BESTSOLFOUND, ps.SCIP_EVENTTYPE.DUALBOUNDIMPROVED):
                self.model.catchEvent(ev, self)

        def eventexec(self, event):
            m = self.model
            self.points.append((m.getSolvingTime(), m.getDualbound(), m.getPrimalbound()))

    return Trace()


def solve(std: StandardForm, *, time_limit, gap, warm_start, threads, settings, verbose) -> Result:
    import pyscipopt as ps

    cfg = settings_for(std, settings)
    t_build = time.perf_counter()
    m = ps.Model()
    m.hideOutput(not verbose)
    x = _add_columns(m, std)
    _add_rows(m, std, x)
    cone_aux = _add_cones(m, std, x)
    epi = _add_objective(m, std, x, cfg["epigraph"])

    level = {"default": ps.SCIP_PARAMSETTING.DEFAULT, "off": ps.SCIP_PARAMSETTING.OFF,
             "fast": ps.SCIP_PARAMSETTING.FAST, "aggressive": ps.SCIP_PARAMSETTING.AGGRESSIVE}
    incumbent = warm_start is not None and warm_start.complete and warm_start.feasible
    heur = cfg["heuristics_with_incumbent"] if incumbent else cfg["heuristics"]
    m.setSeparating(level[cfg["separating"]])
    m.setHeuristics(level[heur])
    m.setPresolve(level[cfg["presolving"]])
    m.setParam("limits/gap", float(gap))
    m.setParam("limits/absgap", 1e-9)
    if time_limit is not None:
        m.setParam("limits/time", float(time_limit))
    m.setParam("parallel/maxnthreads", int(threads))
    m.setParam("randomization/randomseedshift", 0)
    for k, v in cfg["params"].items():
        m.setParam(k, v)
    if warm_start is not None:
        _set_warm_start(m, std, x, cone_aux, epi, warm_start)
    trace = _trace_handler()
    m.includeEventhdlr(trace, "contactmip_trace", "anytime trace of bounds")
    build = time.perf_counter() - t_build

    t0 = time.perf_counter()
    with nullcontext() if verbose else silenced_stdout(), filtered_stderr(SOPLEX_NOISE):
        m.optimize()
    solve_time = time.perf_counter() - t0
    status = _STATUS.get(m.getStatus(), "error")
    xs, obj = best_point(m, std, x), np.inf
    if xs is not None:
        obj = m.getSolObjVal(m.getBestSol())  # SCIP's own claim; solve() recomputes it at xs
    if m.getStatus() == "inforunbd":  # tell the two apart by the convex relaxation
        from ..convex import solve_relaxation
        status = "infeasible" if solve_relaxation(std).status == "infeasible" else "unbounded"
    bound = m.getDualbound()
    bound = np.inf if status == "infeasible" else (-np.inf if abs(bound) >= 1e19 else bound)
    if status == "unbounded":
        xs, obj, bound = None, -np.inf, -np.inf
    if status == "optimal" and xs is None:
        status = "error"
    message = {"infeasible": f"SCIP proved infeasibility (presolve and {m.getNNodes()} nodes)",
               "unbounded": "SCIP found the model unbounded"}.get(status, m.getStatus())
    big = 1e19  # SCIP's infinity in the trace
    points = [(t, lo if abs(lo) < big else -np.inf, up if abs(up) < big else np.inf)
              for t, lo, up in trace.points]
    return Result(status=status, x=xs, objective=obj, bound=float(bound), time=solve_time,
                  nodes=int(m.getNNodes()), backend="scip", message=message,
                  settings={**cfg, "heuristics_used": heur},
                  stats={"build_time": build, "solve_time": solve_time}, trace=points)


def best_point(m, std: StandardForm, x) -> np.ndarray | None:
    """SCIP's best solution in the model's columns ``x``, integers rounded; None without one."""
    if m.getNSols() == 0:
        return None
    sol = m.getBestSol()
    xs = np.array([m.getSolVal(sol, v) for v in x])
    xs[std.integer] = np.round(xs[std.integer])
    return xs


def _add_columns(m, std):
    vt = np.where(std.integer, np.where((std.lb >= 0) & (std.ub <= 1), "B", "I"), "C")
    return [m.addVar(name=f"x{j}", vtype=vt[j],
                     lb=None if not np.isfinite(std.lb[j]) else float(std.lb[j]),
                     ub=None if not np.isfinite(std.ub[j]) else float(std.ub[j]))
            for j in range(std.n)]


def _linexpr(x, cols, vals):
    import pyscipopt as ps
    return ps.quicksum(float(v) * x[j] for j, v in zip(cols, vals))


def _add_rows(m, std, x):
    import pyscipopt as ps
    A = std.A
    for i in range(std.m):
        s, e = A.indptr[i], A.indptr[i + 1]
        if s == e:
            continue
        lo, hi = std.lo[i], std.hi[i]
        expr = _linexpr(x, A.indices[s:e], A.data[s:e])
        m.addCons(ps.scip.ExprCons(expr, lhs=float(lo) if np.isfinite(lo) else None,
                                   rhs=float(hi) if np.isfinite(hi) else None))


def _affine_vars(m, G, h, x, lb=None):
    """Auxiliary variables y = G x + h (one per row of CSR ``G``), optionally with lower bounds."""
    ys = []
    for i in range(G.shape[0]):
        y = m.addVar(lb=None if lb is None or lb[i] is None else lb[i], ub=None)
        s, e = G.indptr[i], G.indptr[i + 1]
        m.addCons(y == _linexpr(x, G.indices[s:e], G.data[s:e]) + float(h[i]))
        ys.append(y)
    return ys


def _add_cones(m, std, x):
    """Each cone as sum y_i^2 <= y_0^2, y_0 >= 0 (SCIP's SOC handler detects it), from
    ``std.soc_stack`` (rotated cones as ||(u - v, 2 r)|| <= u + v); returns (G, h, ys) per cone."""
    import pyscipopt as ps

    G, h, sizes = std.soc_stack()
    out, start = [], 0
    for k in sizes:
        Gk = G[start:start + k]
        ys = _affine_vars(m, Gk, h[start:start + k], x, lb=[0.0] + [None] * (k - 1))
        m.addCons(ps.quicksum(y * y for y in ys[1:]) <= ys[0] * ys[0])
        out.append((Gk, h[start:start + k], ys))
        start += k
    return out


def _add_objective(m, std, x, epigraph):
    """min sum_k t_k + q.x + c0 with w_k y_k^2 <= t_k (per term) or one t for the sum."""
    import pyscipopt as ps
    ys = _affine_vars(m, std.F, std.g, x)
    if epigraph == "per_term":
        ts = [m.addVar(lb=0.0, ub=None) for _ in ys]
        for t, y, w in zip(ts, ys, std.w):
            m.addCons(float(w) * y * y <= t)
    elif epigraph == "block":
        ts = [m.addVar(lb=0.0, ub=None)] if ys else []
        if ys:
            m.addCons(ps.quicksum(float(w) * y * y for y, w in zip(ys, std.w)) <= ts[0])
    else:
        raise ValueError(f"epigraph must be per_term or block, not {epigraph!r}")
    nz = np.flatnonzero(std.q)
    m.setObjective(ps.quicksum(ts) + ps.quicksum(float(std.q[j]) * x[j] for j in nz), "minimize")
    if std.c0:
        m.addObjoffset(float(std.c0))
    return ys, ts, epigraph


def _set_warm_start(m, std, x, cone_aux, epi, ws):
    if ws.complete:
        sol = m.createSol()
        for j, v in enumerate(ws.x):
            m.setSolVal(sol, x[j], float(v))
        for G, h, ys in cone_aux:
            for y, v in zip(ys, G @ ws.x + h):
                m.setSolVal(sol, y, float(v))
        ys, ts, epigraph = epi
        r = std.F @ ws.x + std.g
        for y, v in zip(ys, r):
            m.setSolVal(sol, y, float(v))
        tv = std.w * r * r if epigraph == "per_term" else [float(std.w @ (r * r))]
        for t, v in zip(ts, tv):
            m.setSolVal(sol, t, float(v) * (1 + 1e-9) + 1e-12)
        m.addSol(sol, free=True)
    else:
        sol = m.createPartialSol()
        for j, v in zip(ws.cols, ws.vals):
            m.setSolVal(sol, x[int(j)], float(v))
        m.addSol(sol, free=True)
