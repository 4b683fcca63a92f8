"""bnb against brute-force enumeration on hundreds of tiny random MIQPs: every binary assignment
solved as a convex QP by Clarabel (contactmip.mip.convex, independent of bnb's DAQP/HiGHS)."""
import itertools

import numpy as np
import pytest

from bench.bnb.instances import random_miqp
from contactmip.mip import Model, solve
from contactmip.mip.convex import solve_relaxation


def enumerate_optimum(std):
    ints = np.flatnonzero(std.integer)
    best = np.inf
    for bits in itertools.product([0.0, 1.0], repeat=ints.size):
        if (np.array(bits) < std.lb[ints]).any() or (np.array(bits) > std.ub[ints]).any():
            continue
        sol = solve_relaxation(std, fix=dict(zip(ints.tolist(), bits)))
        if sol.status == "optimal":
            best = min(best, sol.objective)
    return best


def tol(v):
    return 1e-5 * max(1.0, abs(v))


@pytest.mark.parametrize("engine", ["sparse", "daqp"])
@pytest.mark.parametrize("seed", range(8))
def test_random_miqps_match_enumeration(seed, engine):
    rng = np.random.default_rng(1000 + seed)
    infeasible, neighbourhood, reductions = 0, 0, 0
    for i in range(25):
        m, _, _ = random_miqp(rng, nx=3, nz=5, with_zero_cost=bool(i % 2))
        std = m.compile()
        opt = enumerate_optimum(std)
        # every third instance also runs the warm-start neighbourhood search (off by default)
        settings = {"qp_engine": engine, **({"neighbourhood_nodes": 300} if i % 3 == 0 else {})}
        r = solve(std, "bnb", gap=1e-7, settings=settings)
        neighbourhood += r.settings["stats"]["neighbourhood_nodes"]
        reductions += r.settings["stats"]["strong_reductions"]
        if not np.isfinite(opt):
            infeasible += 1
            assert r.status == "infeasible", r.message
            continue
        assert r.status == "optimal", r.message
        assert abs(r.objective - opt) <= tol(opt), (i, r.objective, opt)
        assert r.bound <= opt + tol(opt)
        assert r.check()["ok"]
        assert all(b <= opt + tol(opt) for _, b, _ in r.trace)
    assert infeasible < 25
    assert neighbourhood > 0  # the neighbourhood's answers were checked above too
    assert reductions > 0  # so were answers after strong branching cut one side off


def test_node_limit_keeps_a_valid_bound():
    rng = np.random.default_rng(7)
    for _ in range(20):
        m, _, _ = random_miqp(rng, nx=4, nz=6)
        std = m.compile()
        opt = enumerate_optimum(std)
        r = solve(std, "bnb", gap=1e-7, settings={"node_limit": 2, "neighbourhood_nodes": 0,
                                                  "strong_candidates": 0})
        if np.isfinite(opt):
            assert r.bound <= opt + tol(opt)
            if r.x is not None:
                assert r.objective >= opt - tol(opt) and r.check()["ok"]
        else:
            assert r.x is None


def test_integer_infeasible_but_relaxation_feasible():
    m = Model()
    x = m.add_vars(2, lb=-1, ub=1)
    z = m.add_vars(2, kind="binary")
    m.add(2.0 * z.sum() == 1.0)  # z1 + z2 = 1/2: no binary solution
    m.add_cost_squares(x - 0.2)
    r = solve(m, "bnb")
    assert r.status == "infeasible" and r.x is None and r.bound == np.inf


def test_pure_qp_and_all_fixed_binaries():
    m = Model()
    x = m.add_vars(3, lb=-1, ub=1)
    m.add(x.sum() >= 1.5)
    m.add_cost_squares(x)
    r = solve(m, "bnb", gap=1e-8)
    assert r.status == "optimal" and abs(r.objective - 0.75) < 1e-6 and r.bound <= 0.75 + 1e-8
    z = m.add_vars(2, kind="binary")
    m.set_bounds(z, lb=[1, 0], ub=[1, 0])
    m.implies(z, x[:2] <= 0.4)
    r = solve(m, "bnb", gap=1e-8)
    opt = enumerate_optimum(m.compile())
    assert abs(r.objective - opt) < 1e-6


def test_degenerate_duplicate_rows_and_redundant_equalities():
    m = Model()
    x = m.add_vars(3, lb=-2, ub=2)
    z = m.add_vars(3, kind="binary")
    for _ in range(3):  # the same rows three times, and an implied equality
        m.add(x.sum() - z.sum() == 0.0)
        m.add(x[0] + x[1] <= 1.0)
    m.add(2.0 * x.sum() - 2.0 * z.sum() == 0.0)
    m.implies(z, x <= 0.5, when=0)
    m.add_cost_squares(x - np.array([1.5, 1.5, -0.5]))
    std = m.compile()
    opt = enumerate_optimum(std)
    r = solve(std, "bnb", gap=1e-8)
    assert abs(r.objective - opt) <= tol(opt) and r.bound <= opt + tol(opt)
