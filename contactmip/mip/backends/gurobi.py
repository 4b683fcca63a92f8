"""Gurobi (gurobipy) back-end: optional, detected at run time.

Its pip licence takes models of at most 200 variables (and 200 rows) once any quadratic term
exists; larger models raise :class:`BackendUnavailable`, so it serves as an oracle for small
tests and benchmarks, never as a requirement.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..errors import BackendUnavailable
from ..standard import StandardForm
from ..result import Result

_STATUS = {2: "optimal", 9: "time_limit", 3: "infeasible", 5: "unbounded", 4: "infeasible",
           7: "time_limit", 8: "time_limit", 10: "time_limit", 11: "time_limit", 13: "time_limit"}


def available() -> bool:
    try:
        import gurobipy  # noqa: F401
    except ImportError:
        return False
    return True


def solve(std: StandardForm, *, time_limit, gap, warm_start, threads, settings, verbose) -> Result:
    import gurobipy as gp

    t_build = time.perf_counter()
    env = gp.Env(empty=True)
    env.setParam("OutputFlag", 1 if verbose else 0)
    env.start()
    m = gp.Model(env=env)
    vt = np.where(std.integer, np.where((std.lb >= 0) & (std.ub <= 1), "B", "I"), "C")
    x = m.addMVar(std.n, lb=std.lb, ub=std.ub, vtype=vt)
    A = sp.csr_array(std.A)
    eq = np.isfinite(std.lo) & (std.lo == std.hi)
    hi = np.isfinite(std.hi) & ~eq
    lo = np.isfinite(std.lo) & ~eq
    for rows, sense, rhs in ((eq, "=", std.lo), (hi, "<", std.hi), (lo, ">", std.lo)):
        if rows.any():
            m.addMConstr(sp.csr_matrix(A[rows]), x, sense, rhs[rows])
    for c in std.cones:
        k = c.G.shape[0]
        lb = np.full(k, -np.inf)
        lb[: 1 if c.kind == "soc" else 2] = 0.0
        y = m.addMVar(k, lb=lb)
        m.addConstr(sp.csr_matrix(c.G) @ x - y == -c.h)
        if c.kind == "soc":
            m.addConstr(y[1:] @ y[1:] <= y[0] * y[0])
        else:
            m.addConstr(y[2:] @ y[2:] <= y[0] * y[1])
    P, p, const = std.qp()
    m.setMObjective(sp.csr_matrix(0.5 * P), p, const, xQ_L=x, xQ_R=x, xc=x, sense=gp.GRB.MINIMIZE)
    m.Params.MIPGap = float(gap)
    m.Params.MIPGapAbs = 1e-9
    m.Params.Threads = int(threads)
    if time_limit is not None:
        m.Params.TimeLimit = float(time_limit)
    for k, v in settings.items():
        m.setParam(k, v)
    if warm_start is not None:
        start = np.full(std.n, gp.GRB.UNDEFINED)
        if warm_start.complete:
            start[:] = warm_start.x
        else:
            start[warm_start.cols] = warm_start.vals
        x.Start = start
    build = time.perf_counter() - t_build
    points: list[tuple[float, float, float]] = []

    def trace(model, where):  # anytime (time, bound, incumbent) whenever either changes
        if where == gp.GRB.Callback.MIP:
            cb = gp.GRB.Callback
            p = (model.cbGet(cb.RUNTIME), model.cbGet(cb.MIP_OBJBND), model.cbGet(cb.MIP_OBJBST))
            if not points or p[1:] != points[-1][1:]:
                points.append(p)

    try:
        m.optimize(trace)
        if m.Status == 4:  # infeasible or unbounded: ask again without dual reductions
            m.Params.DualReductions = 0
            m.optimize()
    except gp.GurobiError as err:
        if err.errno == 10010:
            raise BackendUnavailable(f"gurobi: {err} ({std.n} variables)") from err
        return Result(status="error", backend="gurobi", message=str(err))
    status = _STATUS.get(m.Status, "error")
    xs = np.asarray(x.X) if m.SolCount > 0 else None
    if xs is not None:
        xs[std.integer] = np.round(xs[std.integer])
    obj = float(m.ObjVal) if xs is not None else np.inf  # Gurobi's claim; solve() recomputes it
    if status == "infeasible":
        bound = np.inf
    elif status == "unbounded":
        xs, obj, bound = None, -np.inf, -np.inf
    else:
        bound = float(m.ObjBound) if std.integer.any() else float(m.ObjVal)
    message = {"infeasible": f"Gurobi proved infeasibility ({int(m.NodeCount)} nodes)"}.get(status, "")
    big = 1e99  # Gurobi's infinity in the trace
    points = [(t, lo if abs(lo) < big else -np.inf, up if abs(up) < big else np.inf)
              for t, lo, up in points]
    out = Result(status=status, x=xs, objective=obj, bound=bound, time=m.Runtime,
                 nodes=int(m.NodeCount), backend="gurobi", message=message, settings=dict(settings),
                 stats={"build_time": build, "solve_time": m.Runtime}, trace=points)
    m.dispose()
    env.dispose()
    return out
