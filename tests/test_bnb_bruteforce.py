"""bnb against brute-force enumeration on hundreds of tiny random MIQPs: every binary assignment
solved as a convex QP by Clarabel (contactmip.mip.convex, independent of bnb's DAQP/HiGHS).
Every way the search can end (gap proven with a node in hand or the tree empty, node and time
limits, infeasibility, warm starts accepted or rejected, Session re-solves) must leave a bound
at most the enumerated optimum."""
import collections
import itertools
from dataclasses import replace

import numpy as np
import pytest

from bench.bnb.instances import random_miqp
from contactmip.mip import Model, solve
from contactmip.mip.convex import solve_relaxation


def assignments(std):
    """(cost, bits, point) of every binary assignment within the bounds, cheapest first
    (cost inf, point None: infeasible)."""
    ints = np.flatnonzero(std.integer)
    out = []
    for bits in itertools.product([0.0, 1.0], repeat=ints.size):
        if (np.array(bits) < std.lb[ints]).any() or (np.array(bits) > std.ub[ints]).any():
            continue
        sol = solve_relaxation(std, fix=dict(zip(ints.tolist(), bits)))
        ok = sol.status == "optimal"
        out.append((sol.objective if ok else np.inf, np.array(bits), sol.x if ok else None))
    return sorted(out, key=lambda t: t[0])


def enumerate_optimum(std):
    table = assignments(std)
    return table[0][0] if table else np.inf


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
        neighbourhood += r.stats["neighbourhood_nodes"]
        reductions += r.stats["strong_reductions"]
        if not np.isfinite(opt):
            infeasible += 1
            assert r.status == "infeasible", r.message
            continue
        assert r.status == "optimal", r.message
        assert abs(r.objective - opt) <= tol(opt), (i, r.objective, opt)
        assert r.bound <= opt + tol(opt)
        assert r.check().ok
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
                assert r.objective >= opt - tol(opt) and r.check().ok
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


def assert_true_bound(r, opt, gap):
    """bound <= optimum <= objective, on the result and along its trace; "optimal" means the
    incumbent is within the gap of the optimum."""
    assert r.status != "error", r.message
    assert r.bound <= opt + tol(opt), (r.status, r.bound, opt, r.stats["end"])
    assert all(b <= opt + tol(opt) for _, b, _ in r.trace)
    if not np.isfinite(opt):
        assert r.x is None and r.status in ("infeasible", "time_limit")
        return
    if r.x is not None:
        assert r.objective >= opt - tol(opt) and r.check().ok
    if r.status == "optimal":
        assert r.objective - opt <= max(gap * abs(r.objective), 1e-6) + tol(opt)


# (gap, time limit, settings): gap stops at the root and in dives (plunge 1: always dive; the
# warm-start neighbourhood search improves the incumbent while a child is in hand), node limits,
# a time limit already passed
RUNS = [(1e-7, None, {}), (0.05, None, {}), (0.3, None, {"plunge": 1.0}),
        (0.05, None, {"plunge": 1.0, "neighbourhood_nodes": 300, "heuristic_every": 1}),
        (1e-7, None, {"node_limit": 0}), (1e-7, None, {"node_limit": 2, "strong_candidates": 0}),
        (1e-7, 1e-9, {})]


def run_all(std, z, opt, starts):
    """Every RUNS entry from every warm start; returns how each ended: (end, node in hand?)."""
    ends = collections.Counter()
    for ws in starts:
        for gap, limit, settings in RUNS:
            r = solve(std, "bnb", gap=gap, time_limit=limit, warm_start=ws, settings=settings)
            stats = r.stats
            ends[stats["end"], stats["end_depth"]] += 1
            assert_true_bound(r, opt, gap)
            if r.warm_start == "accepted" and isinstance(ws, np.ndarray):
                assert r.objective <= std.objective(ws) + tol(opt)
    return ends


@pytest.mark.parametrize("seed", range(4))
def test_every_end_and_warm_start_keeps_a_true_bound(seed):
    """Warm starts: none, a worse assignment's full point, its binaries alone, an infeasible
    assignment's binaries, a point outside every bound, two binaries only."""
    rng = np.random.default_rng(2000 + seed)
    ends = collections.Counter()
    for i in range(8):
        m, _, z = random_miqp(rng, nx=3, nz=5, with_zero_cost=bool(i % 2))
        std = m.compile()
        table = assignments(std)
        feasible = [t for t in table if np.isfinite(t[0])]
        starts = [None, np.full(std.n, 5.0), {z[:2]: [1.0, 0.0]}]
        if len(feasible) > 1:
            worse = feasible[min(2, len(feasible) - 1)]
            starts += [worse[2], {z: worse[1]}]
        if not np.isfinite(table[-1][0]):
            starts.append({z: table[-1][1]})
        ends += run_all(std, z, table[0][0], starts)
    got = {(end, min(depth, 1)) for end, depth in ends}
    # the gap proven with no node in hand and with the root in hand; both limits
    assert {("gap", -1), ("gap", 0), ("nodes", 0), ("nodes", 1), ("time", 0)} <= got, ends


def test_gap_proven_in_a_dive_keeps_the_node_bound():
    """The neighbourhood search improves the incumbent while the child dived into is in hand,
    and the gap is proven before that child is solved: its bound stays in the global bound."""
    rng = np.random.default_rng(2000)
    in_dive = 0
    for i in range(16):
        m, _, z = random_miqp(rng, nx=4, nz=7, with_zero_cost=bool(i % 2))
        std = m.compile()
        opt = enumerate_optimum(std)
        for gap in (0.05, 0.01):
            r = solve(std, "bnb", gap=gap, settings={"plunge": 1.0, "neighbourhood_nodes": 300,
                                                     "heuristic_every": 1})
            in_dive += r.stats["end_depth"] > 0
            assert_true_bound(r, opt, gap)
    assert in_dive >= 1


def enumerated_miqps(rng, count: int):
    """``count`` random MIQPs (3 continuous, 5 binaries; every other one with zero-cost
    columns) with their feasible binary assignments enumerated, cheapest first:
    ``(i, z, std, feasible)``, skipping those with no feasible assignment."""
    for i in range(count):
        m, _, z = random_miqp(rng, nx=3, nz=5, with_zero_cost=bool(i % 2))
        std = m.compile()
        feasible = [t for t in assignments(std) if np.isfinite(t[0])]
        if feasible:
            yield i, z, std, feasible


def test_collapse_onto_the_incumbent_is_not_a_bound():
    """Warm-started from a worse assignment, the root proves a 30 % gap while it is still in
    hand: the bound is the root's, not the incumbent's cost."""
    seen = 0
    for i, z, std, feasible in enumerated_miqps(np.random.default_rng(0), 40):
        if len(feasible) < 2 or feasible[1][0] - feasible[0][0] < 1e-3 * abs(feasible[0][0]):
            continue
        opt = feasible[0][0]
        r = solve(std, "bnb", gap=0.3, warm_start={z: feasible[1][1]})
        seen += r.nodes == 0 and r.objective > opt + tol(opt)
        assert r.status == "optimal" and r.bound <= opt + tol(opt), (i, r.bound, opt, r.objective)
    assert seen >= 3  # cases where the incumbent stayed worse than the optimum at the root


def test_session_resolves_keep_a_true_bound():
    """A Session's re-runs start from the previous answer (an incumbent before the root is
    solved): with binaries fixed one way and another, and a 30 % gap."""
    from contactmip.mip.bnb import Session

    rng = np.random.default_rng(31)
    for _ in range(6):
        m, _, z = random_miqp(rng, nx=3, nz=5)
        std = m.compile()
        ses = Session(std)
        for k in range(6):
            lb, ub = std.lb.copy(), std.ub.copy()
            j = z.idx[k % 5]
            lb[j] = ub[j] = float(k % 2)
            sub = replace(std, lb=lb, ub=ub)
            opt = enumerate_optimum(sub)
            for gap in (1e-7, 0.3):
                r = ses.solve(lb, ub, gap=gap)
                assert_true_bound(r, opt, gap)


@pytest.mark.parametrize("offset", [1e-2, 3e-3])
def test_small_objectives_are_proven(offset):
    """The cost's minimiser moved to ``offset`` from a feasible point (objective ~offset^2, as
    a UAV plan's velocity cost over a short move, ~3e-5; the curvature unchanged): the node
    solves' tolerance follows the objective, so the tree closes within the relative gap (it
    used to stop each node at an absolute 1e-3 and report "tree exhausted")."""
    rng = np.random.default_rng(41)
    for _ in range(8):
        m, x, _ = random_miqp(rng, nx=3, nz=4, with_zero_cost=False)
        y = m.add_vars(2, lb=-10.0, ub=10.0, name="y")   # zero-cost columns in wide boxes
        m.add(y - rng.normal(size=(2, 3)) @ x == 0.0)
        std = m.compile()
        best = assignments(std)[0]
        if not np.isfinite(best[0]):
            continue
        g = -(std.F @ best[2]) + offset * rng.normal(size=std.g.size)
        near = replace(std, g=g, _qp=None)
        opt = enumerate_optimum(near)
        r = solve(near, "bnb", gap=0.01)
        assert r.status == "optimal", r.message
        assert_true_bound(r, opt, 0.01)


def test_session_offers_a_feasible_start_before_the_root():
    """A Session given a feasible full start (or only its binaries) keeps it as the incumbent
    (or something better) however early the search stops -- node limit 0 or 1, a time limit
    shorter than the root -- on its first tick and on later ones; an infeasible start's
    binaries are repaired; every bound stays at most the enumerated optimum."""
    from contactmip.mip.bnb import Session

    seen = 0
    for i, z, std, feasible in enumerated_miqps(np.random.default_rng(53), 10):
        opt = feasible[0][0]
        cost, bits, point = feasible[-1]          # the worst feasible assignment
        seen += 1
        for limits in ({"node_limit": 0}, {"node_limit": 1}, {"time_limit": 1e-6}):
            ses = Session(std, {"node_limit": limits.get("node_limit")})
            for start in (point, {z: bits}, point, point + 0.5 * (~std.integer)):
                r = ses.solve(gap=1e-9, time_limit=limits.get("time_limit"), warm_start=start)
                assert r.bound <= opt + tol(opt), (i, limits, r.bound, opt)
                assert all(b <= opt + tol(opt) for _, b, _ in r.trace)
                if start is point or isinstance(start, dict):
                    assert r.x is not None, (i, limits, r.status, r.message)
                    assert r.objective <= cost + tol(cost) and r.check().ok
                if r.x is not None:
                    assert r.objective >= opt - tol(opt) and r.check().ok
    assert seen >= 5
