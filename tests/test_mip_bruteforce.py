"""Tiny random MIQPs and MIQCQPs checked against brute force: every binary assignment solved as
its own convex problem, built here directly for Clarabel (not through the model's big-M rows)."""
import itertools

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp

from contactmip.mip import Model, backend_available, solve


def random_instance(rng, nx=3, nz=5, with_cone=False):
    """Data of a tiny MIQ(CQ)P with a known feasible point; constraints:
    G [x; z] <= h,  z_i = 1 => a_i . x <= c_i,  optionally ||x[:2] - p|| <= r."""
    x0 = rng.uniform(-1, 1, nx)
    z0 = rng.integers(0, 2, nz).astype(float)
    G = rng.normal(size=(4, nx + nz))
    h = G @ np.concatenate([x0, z0]) + rng.uniform(0.0, 0.5, 4)
    a = rng.normal(size=(nz, nx))
    c = np.where(z0 > 0, a @ x0 + rng.uniform(0, 0.3, nz), rng.normal(size=nz))
    L = rng.normal(size=(nx + nz, nx + nz)) * 0.7
    d = rng.normal(size=nx + nz)
    cone = None
    if with_cone:
        p = x0[:2] + rng.normal(scale=0.2, size=2)
        cone = (p, np.linalg.norm(x0[:2] - p) + rng.uniform(0.05, 0.4))
    return dict(nx=nx, nz=nz, G=G, h=h, a=a, c=c, L=L, d=d, cone=cone, lb=-2.0, ub=2.0)


def build(inst):
    m = Model("tiny")
    x = m.add_vars(inst["nx"], lb=inst["lb"], ub=inst["ub"], name="x")
    z = m.add_vars(inst["nz"], kind="binary", name="z")
    from contactmip.mip import vstack
    xz = vstack([x, z])
    m.add(inst["G"] @ xz <= inst["h"], "G")
    m.implies(z, inst["a"] @ x <= inst["c"], name="imp")
    m.add_cost_squares(inst["L"] @ xz + inst["d"])
    m.add_cost_linear(0.3 * x.sum())
    if inst["cone"] is not None:
        p, r = inst["cone"]
        m.add_soc(r, x[:2] - p)
    return m, x, z


def brute_force(inst):
    """Optimum over all binary assignments, each a convex QP/SOCP solved by Clarabel."""
    nx, nz = inst["nx"], inst["nz"]
    n = nx + nz
    best = np.inf
    P = 2 * inst["L"].T @ inst["L"]
    q = 2 * inst["L"].T @ inst["d"]
    q[:nx] += 0.3
    const = inst["d"] @ inst["d"]
    for bits in itertools.product([0.0, 1.0], repeat=nz):
        zb = np.array(bits)
        rows, rhs = [inst["G"]], [inst["h"]]
        on = zb > 0
        if on.any():
            rows.append(np.hstack([inst["a"][on], np.zeros((on.sum(), nz))]))
            rhs.append(inst["c"][on])
        I = np.eye(n)
        rows += [I[:nx], -I[:nx]]
        rhs += [np.full(nx, inst["ub"]), np.full(nx, -inst["lb"])]
        Aineq, bineq = np.vstack(rows), np.concatenate(rhs)
        Aeq, beq = I[nx:], zb
        A = [Aeq, Aineq]
        b = [beq, bineq]
        cones = [clarabel.ZeroConeT(nz), clarabel.NonnegativeConeT(len(bineq))]
        if inst["cone"] is not None:
            p, r = inst["cone"]
            S = np.zeros((3, n))
            S[1, 0] = S[2, 1] = -1.0  # s = (r, x0 - p0, x1 - p1)
            A.append(S)
            b.append(np.array([r, -p[0], -p[1]]))
            cones.append(clarabel.SecondOrderConeT(3))
        s = clarabel.DefaultSettings()
        s.verbose = False
        solver = clarabel.DefaultSolver(sp.csc_matrix(np.triu(P)), q, sp.csc_matrix(np.vstack(A)),
                                        np.concatenate(b), cones, s)
        sol = solver.solve()
        if str(sol.status) == "Solved":
            best = min(best, sol.obj_val + const)
    return best


BACKENDS = ["scip"] + (["gurobi"] if backend_available("gurobi") else [])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("with_cone", [False, True])
def test_random_tiny_models_match_brute_force(backend, with_cone):
    rng = np.random.default_rng(7 if with_cone else 3)
    for trial in range(12):
        inst = random_instance(rng, nz=int(rng.integers(3, 8)), with_cone=with_cone)
        opt = brute_force(inst)
        m, x, z = build(inst)
        r = solve(m, backend, gap=1e-7, time_limit=30)
        assert r.status == "optimal", (trial, r.summary())
        tol = 1e-5 * max(1.0, abs(opt))
        assert abs(r.objective - opt) <= tol, (trial, r.objective, opt)
        assert r.bound <= opt + tol
        check = r.check(tol=1e-5)
        assert check.ok, check.to_dict()


@pytest.mark.parametrize("tighten", ["propagate", "lp"])
def test_tightening_keeps_the_optimum(tighten):
    rng = np.random.default_rng(11)
    for _ in range(6):
        inst = random_instance(rng, nz=5)
        opt = brute_force(inst)
        m, _, _ = build(inst)
        r = solve(m, "scip", gap=1e-7, tighten=tighten)
        assert abs(r.objective - opt) <= 1e-5 * max(1, abs(opt))
        assert r.std.bigm.M.max() <= r.std.bigm.M_interval.max() + 1e-9


def test_infeasible_only_in_integers():
    m = Model()
    z = m.add_vars(2, kind="binary")
    x = m.add_vars(1, lb=-1, ub=1)
    m.add(z[0] + z[1] == 1)
    m.add(z[0] - z[1] == 0)  # LP-feasible at z = (.5, .5), integer-infeasible
    m.add_cost_squares(x)
    for b in BACKENDS:
        r = solve(m, b)
        assert r.status == "infeasible", r.summary()
        assert r.x is None and "infeasib" in r.message


def test_unbounded_reported():
    m = Model()
    x = m.add_vars(2)
    z = m.add_vars(1, kind="binary")
    m.add(x[0] + z >= 0)
    m.add_cost_linear(-x[1])
    for b in BACKENDS:
        r = solve(m, b)
        assert r.status == "unbounded", r.summary()
        assert r.x is None and r.objective == -np.inf


def test_time_limit_returns_incumbent_and_valid_bound():
    rng = np.random.default_rng(5)
    m = Model()
    n = 60
    z = m.add_vars(n, kind="binary")
    x = m.add_vars(n, lb=-5, ub=5)
    m.implies(z, x >= 1)
    m.implies(z, x <= -1, when=0)
    Lm = rng.normal(size=(n, n))
    m.add_cost_squares(Lm @ x - rng.normal(size=n) * 4)
    r = solve(m, "scip", time_limit=0.5, gap=0.0)
    assert r.status in ("time_limit", "optimal")
    assert r.x is not None and r.bound <= r.objective + 1e-6
    assert r.check().ok
