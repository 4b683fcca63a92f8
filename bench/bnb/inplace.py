"""SCIP and Gurobi models kept across the one-step controller's ticks and updated in place: the
same chance that ``contactmip.mip.bnb.Session`` gets (one structure; new bounds, row sides and
coefficients each tick; the previous answer as the warm start).

Each is built once from the first tick's compiled model, as ``contactmip.mip.backends`` builds
it (SCIP: the problem class's preset, one epigraph per cost square; Gurobi: the quadratic
objective), and then follows the ticks:
- SCIP (pyscipopt): ``freeTransform()`` back to the original problem, then ``chgVarLb`` /
  ``chgVarUb``, ``chgLhs`` / ``chgRhs`` and ``chgCoefLinear`` on the changed entries only; the
  previous answer is the warm start as ``solve(warm_start=...)`` makes one: as it is when it is
  feasible at the new tick, else its integers completed by one convex solve (timed with the
  tick); a feasible start gets the preset's heuristics-with-incumbent setting, as in ``solve``.
  SCIP's own partial solutions are not used: they stay in its storage across
  ``freeTransform()`` until it refuses the next one ("limit reached").
- Gurobi (gurobipy): one environment and model; ``LB`` / ``UB`` / ``RHS`` set and ``chgCoeff``
  on the changed entries, the previous answer as ``Start`` (Gurobi repairs an infeasible start
  itself), and ``optimize()`` again.
A tick whose cost, integers or row pattern (equality / finite sides) differ from the built
model's rebuilds it (``rebuilds`` counts them). Cones are not supported (the one-step MIQP
has none).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from contactmip.mip import BackendUnavailable, Result, StandardForm
from contactmip.mip.warmstart import WarmStart, completed, prepare


def _pattern(std: StandardForm):
    eq = np.isfinite(std.lo) & (std.lo == std.hi)
    return eq, np.isfinite(std.hi) & ~eq, np.isfinite(std.lo) & ~eq


def changed(old: StandardForm, new: StandardForm):
    """(columns whose bounds changed, rows whose sides changed, (row, col, value) of A's changed
    entries, zeros included)."""
    cols = np.flatnonzero((old.lb != new.lb) | (old.ub != new.ub))
    rows = np.flatnonzero((old.lo != new.lo) | (old.hi != new.hi))
    d = (sp.csr_matrix(new.A) - sp.csr_matrix(old.A)).tocoo()
    keep = d.data != 0
    A = sp.csr_matrix(new.A)
    entries = [(int(i), int(j), float(A[i, j])) for i, j in zip(d.row[keep], d.col[keep])]
    return cols, rows, entries


def _same_structure(old: StandardForm, new: StandardForm) -> bool:
    """Same columns, integers, cost and row pattern: what an update in place keeps."""
    if old.n != new.n or old.m != new.m or new.cones or old.c0 != new.c0:
        return False
    same_cost = (sp.csr_matrix(old.F) != sp.csr_matrix(new.F)).nnz == 0 and all(
        np.array_equal(getattr(old, k), getattr(new, k)) for k in ("g", "w", "q", "integer"))
    return same_cost and all(np.array_equal(a, b) for a, b in zip(_pattern(old), _pattern(new)))


class _InPlace:
    """Common driver: build once, then update and re-solve; ``solve`` returns a Result."""

    name = ""

    def __init__(self):
        self.std: StandardForm | None = None
        self.previous: np.ndarray | None = None
        self.rebuilds = 0

    def solve(self, std: StandardForm, gap: float) -> Result:
        if std.cones:
            raise ValueError(f"{self.name} in place: cones are not supported")
        if self.std is None or not _same_structure(self.std, std):
            self.rebuilds += self.std is not None
            if self.previous is not None and self.previous.size != std.n:
                self.previous = None
            self._build(std, gap)
        else:
            self._update(std, *changed(self.std, std))
        self.std = std
        result = self._optimize(std)
        if result.x is not None:
            self.previous = result.x
        return result

    def close(self) -> None:
        """Free what the solver holds (Gurobi: its model and environment)."""


class ScipInPlace(_InPlace):
    name = "scip"

    def _build(self, std, gap):
        import pyscipopt as ps

        from contactmip.mip.backends.scip import settings_for

        self.cfg = settings_for(std, {})
        if self.cfg["epigraph"] != "per_term":
            raise ValueError("scip in place: only the per-term epigraph is built")
        m = ps.Model()
        m.hideOutput(True)
        vt = np.where(std.integer, np.where((std.lb >= 0) & (std.ub <= 1), "B", "I"), "C")
        inf = lambda v: None if not np.isfinite(v) else float(v)  # noqa: E731
        x = [m.addVar(name=f"x{j}", vtype=vt[j], lb=inf(std.lb[j]), ub=inf(std.ub[j]))
             for j in range(std.n)]
        A = sp.csr_matrix(std.A)
        self.cons = []
        for i in range(std.m):
            s, e = A.indptr[i], A.indptr[i + 1]
            expr = ps.quicksum(float(v) * x[j] for j, v in zip(A.indices[s:e], A.data[s:e])) \
                if e > s else 0.0 * x[0]
            self.cons.append(m.addCons(ps.scip.ExprCons(expr, lhs=inf(std.lo[i]),
                                                        rhs=inf(std.hi[i]))))
        F = sp.csr_matrix(std.F)
        self.aux = []
        for k in range(F.shape[0]):   # y_k = F_k x + g_k and w_k y_k^2 <= t_k
            y, t = m.addVar(lb=None), m.addVar(lb=0.0)
            s, e = F.indptr[k], F.indptr[k + 1]
            m.addCons(y == ps.quicksum(float(v) * x[j] for j, v in
                                       zip(F.indices[s:e], F.data[s:e])) + float(std.g[k]))
            m.addCons(float(std.w[k]) * y * y <= t)
            self.aux.append((y, t))
        nz = np.flatnonzero(std.q)
        m.setObjective(ps.quicksum(t for _, t in self.aux)
                       + ps.quicksum(float(std.q[j]) * x[j] for j in nz), "minimize")
        if std.c0:
            m.addObjoffset(float(std.c0))
        level = {"default": ps.SCIP_PARAMSETTING.DEFAULT, "off": ps.SCIP_PARAMSETTING.OFF,
                 "fast": ps.SCIP_PARAMSETTING.FAST, "aggressive": ps.SCIP_PARAMSETTING.AGGRESSIVE}
        m.setSeparating(level[self.cfg["separating"]])
        m.setPresolve(level[self.cfg["presolving"]])
        m.setParam("limits/gap", float(gap))
        m.setParam("limits/absgap", 1e-9)
        m.setParam("parallel/maxnthreads", 1)
        m.setParam("randomization/randomseedshift", 0)
        for k, v in self.cfg["params"].items():
            m.setParam(k, v)
        self.m, self.x, self.level, self.fresh = m, x, level, True

    def _update(self, std, cols, rows, entries):
        m, x = self.m, self.x
        m.freeTransform()
        for j in cols:
            m.chgVarLb(x[j], None if not np.isfinite(std.lb[j]) else float(std.lb[j]))
            m.chgVarUb(x[j], None if not np.isfinite(std.ub[j]) else float(std.ub[j]))
        for i in rows:
            m.chgLhs(self.cons[i], None if not np.isfinite(std.lo[i]) else float(std.lo[i]))
            m.chgRhs(self.cons[i], None if not np.isfinite(std.hi[i]) else float(std.hi[i]))
        for i, j, v in entries:
            m.chgCoefLinear(self.cons[i], x[j], v)
        self.fresh = False

    def _optimize(self, std) -> Result:
        from contactmip.mip.backends.scip import SOPLEX_NOISE, _STATUS, best_point
        from contactmip.mip.quiet import filtered_stderr, silenced_stdout

        m, x = self.m, self.x
        ws = None
        if self.previous is not None:   # as solve(warm_start=...): its integers, completed
            ws = prepare(std, self.previous)
            if not ws.feasible:
                ints = np.flatnonzero(std.integer)
                ws = completed(std, WarmStart(ints, self.previous[ints], None, False, np.inf))
        incumbent = ws is not None and ws.feasible
        m.setHeuristics(self.level[self.cfg["heuristics_with_incumbent" if incumbent
                                             else "heuristics"]])
        if incumbent:
            sol = m.createSol()
            for j, v in enumerate(ws.x):
                m.setSolVal(sol, x[j], float(v))
            r = std.F @ ws.x + std.g
            for (y, t), rk, w in zip(self.aux, r, std.w):
                m.setSolVal(sol, y, float(rk))
                m.setSolVal(sol, t, float(w * rk * rk) * (1 + 1e-9) + 1e-12)
            m.addSol(sol, free=True)
        with silenced_stdout(), filtered_stderr(SOPLEX_NOISE):
            m.optimize()
        status = _STATUS.get(m.getStatus(), "error")
        xs = best_point(m, std, x)
        obj = np.inf if xs is None else std.objective(xs)
        bound = m.getDualbound()
        bound = np.inf if status == "infeasible" else (-np.inf if abs(bound) >= 1e19 else bound)
        return Result(status=status, x=xs, objective=obj, bound=float(bound),
                      time=m.getSolvingTime(), nodes=int(m.getNNodes()), backend="scip", std=std,
                      message=m.getStatus())


class GurobiInPlace(_InPlace):
    name = "gurobi"

    def _build(self, std, gap):
        import gurobipy as gp

        if getattr(self, "env", None) is None:
            self.env = gp.Env(empty=True)
            self.env.setParam("OutputFlag", 0)
            self.env.start()
        m = gp.Model(env=self.env)
        vt = np.where(std.integer, np.where((std.lb >= 0) & (std.ub <= 1), "B", "I"), "C")
        xm = m.addMVar(std.n, lb=std.lb, ub=std.ub, vtype=vt)
        A = sp.csr_matrix(std.A)
        self.cons: list[list] = [[] for _ in range(std.m)]   # per row: its Gurobi rows and sides
        for rows, sense, side in zip(_pattern(std), "=<>", ("lo", "hi", "lo")):
            idx = np.flatnonzero(rows)
            if idx.size:
                c = m.addMConstr(A[idx], xm, sense, getattr(std, side)[idx]).tolist()
                for i, ci in zip(idx, c):
                    self.cons[i].append((ci, side))
        P, p, const = std.qp()
        m.setMObjective(sp.csr_matrix(0.5 * P), p, const, xQ_L=xm, xQ_R=xm, xc=xm,
                        sense=gp.GRB.MINIMIZE)
        m.Params.MIPGap = float(gap)
        m.Params.MIPGapAbs = 1e-9
        m.Params.Threads = 1
        if getattr(self, "m", None) is not None:
            self.m.dispose()
        self.m, self.xm, self.x = m, xm, xm.tolist()

    def _update(self, std, cols, rows, entries):
        m, x = self.m, self.x
        if cols.size:
            v = [x[j] for j in cols]
            m.setAttr("LB", v, std.lb[cols].tolist())
            m.setAttr("UB", v, std.ub[cols].tolist())
        for i in rows:
            for c, side in self.cons[i]:
                c.RHS = float(getattr(std, side)[i])
        for i, j, v in entries:
            for c, _ in self.cons[i]:
                m.chgCoeff(c, x[j], v)

    def _optimize(self, std) -> Result:
        from contactmip.mip.backends.gurobi import _STATUS

        import gurobipy as gp

        m = self.m
        if self.previous is not None:
            m.setAttr("Start", self.x, self.previous.tolist())
        try:
            m.optimize()
        except gp.GurobiError as err:
            if err.errno == 10010:   # beyond the size-limited licence, as the back-end says
                raise BackendUnavailable(f"gurobi: {err} ({std.n} variables)") from err
            return Result(status="error", backend="gurobi", std=std, message=str(err))
        status = _STATUS.get(m.Status, "error")
        xs = np.asarray(self.xm.X) if m.SolCount > 0 else None
        if xs is not None:
            xs = xs.copy()
            xs[std.integer] = np.round(xs[std.integer])
        obj = std.objective(xs) if xs is not None else np.inf
        bound = float(m.ObjBound) if m.SolCount > 0 else -np.inf
        return Result(status=status, x=xs, objective=obj, bound=bound, time=m.Runtime,
                      nodes=int(m.NodeCount), backend="gurobi", std=std)

    def close(self) -> None:
        if getattr(self, "m", None) is not None:
            self.m.dispose()
            self.env.dispose()
            self.m = None


INPLACE = {"scip": ScipInPlace, "gurobi": GurobiInPlace}
