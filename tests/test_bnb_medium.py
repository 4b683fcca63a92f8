"""bnb on the project's cart-pole hybrid MPC MIQPs (contactmip.contact via
contactmip.lvis.trajopt) against SCIP and (where its licence admits the model) Gurobi; warm
starts (full, binaries only, shifted plans, worse and infeasible ones), gap stops, node and time
limits, the anytime trace and Session re-solves; every bound at most the reference optimum."""
from dataclasses import replace

import numpy as np
import pytest

from bench.bnb.instances import cartpole_frictionless_instance, draw_state, one_step
from contactmip.mip import BackendUnavailable, backend_available, solve
from contactmip.mip.bnb.heuristics import shift_plan


def within(r, ref, gap):
    """Both results are proven within ``gap``: their intervals must overlap."""
    assert r.bound <= ref.objective + 1e-6 * abs(ref.objective)
    assert ref.bound <= r.objective + 1e-6 * abs(r.objective)
    assert r.objective <= ref.objective * (1 + gap) + 1e-6


def feasible_state(seed, N, frictionless=True):
    rng = np.random.default_rng(seed)
    for _ in range(30):
        P = one_step(draw_state(rng), frictionless, N=N)
        r = solve(P.model, "bnb", gap=1e-2, time_limit=30)
        if r.status == "optimal":
            return P, r
    raise AssertionError("no feasible initial state")


def test_short_horizon_against_scip():
    P, _ = feasible_state(1, 6, frictionless=False)
    ref = solve(P.model, "scip", gap=1e-6, time_limit=60)
    assert ref.status == "optimal"
    r = solve(P.model, "bnb", gap=1e-6, time_limit=60)
    assert r.status == "optimal" and r.check().ok
    within(r, ref, 1e-5)
    ts, bs, objs = np.array(r.trace).T
    assert (np.diff(ts) >= 0).all() and (objs[1:] <= objs[:-1]).all()
    assert (bs <= ref.objective * (1 + 1e-6) + 1e-9).all()


@pytest.mark.skipif(not backend_available("gurobi"), reason="gurobi not installed")
def test_horizon_ten_against_gurobi():
    P, _ = feasible_state(2, 10)
    try:
        ref = solve(P.model, "gurobi", gap=1e-6, time_limit=60)
    except BackendUnavailable:
        pytest.skip("model beyond the gurobi pip licence")
    r = solve(P.model, "bnb", gap=1e-4, time_limit=60)
    assert r.status == "optimal" and r.check().ok
    within(r, ref, 1e-4)


def test_warm_starts_full_binaries_only_and_shifted():
    P, r = feasible_state(3, 8)
    z = P.horizon.z
    full = solve(P.model, "bnb", gap=1e-3, warm_start=r)
    assert full.warm_start == "accepted" and full.objective <= r.objective + 1e-6
    zs = r.value(z)
    part = solve(P.model, "bnb", gap=1e-3, warm_start={z: zs})
    assert part.warm_start in ("accepted", "rejected") and part.check().ok
    assert abs(part.objective - r.objective) <= 1e-3 * r.objective + 1e-6
    shifted = shift_plan(zs)
    assert shifted.shape == zs.shape and (shifted[:-1] == zs[1:]).all() and (shifted[-1] == zs[-1]).all()
    # next problem of a receding-horizon sequence, warm-started with the shifted plan
    P2 = one_step(r.value(P.horizon.x)[1], True, N=8)
    nxt = solve(P2.model, "bnb", gap=1e-3, warm_start={P2.horizon.z: shifted}, time_limit=30)
    ref = solve(P2.model, "scip", gap=1e-3, time_limit=60)
    within(nxt, ref, 2e-3)


def test_time_limit_returns_certified_pair():
    inst = cartpole_frictionless_instance(np.random.default_rng(4))
    std = inst.model.compile()
    r = solve(std, "bnb", gap=0.0, time_limit=0.3, warm_start=inst.warm_start)
    ref = solve(std, "scip", gap=1e-4, time_limit=60, warm_start=inst.warm_start)
    assert r.status in ("time_limit", "optimal")
    assert r.bound <= ref.objective * (1 + 1e-6)
    if r.x is not None:
        assert r.check().ok and r.objective >= ref.bound - 1e-6 * abs(ref.bound)


def test_session_resolves_with_new_bounds():
    """The controller's re-solve: the same rows, the input limits tightened per call."""
    from contactmip.mip.bnb import Session

    P, _ = feasible_state(9, 3)
    std = P.model.compile()
    ses = Session(std)
    idx = P.horizon.u.idx.reshape(-1)
    for scale in (1.0, 0.6, 0.3, 0.1, 0.02):
        lb, ub = std.lb.copy(), std.ub.copy()
        lb[idx], ub[idx] = scale * std.lb[idx], scale * std.ub[idx]
        r = ses.solve(lb, ub, gap=1e-6)
        ref = solve(replace(std, lb=lb, ub=ub), "scip", gap=1e-5, time_limit=30)
        assert r.status == ref.status
        if ref.status == "optimal":
            within(r, ref, 1e-4)
            assert r.check().ok and (r.x[idx] <= ub[idx] + 1e-9).all()


def test_session_rejects_bounds_outside_the_compiled_model():
    from contactmip.mip import ModelError
    from contactmip.mip.bnb import Session

    P = one_step(np.array([0.0, 0.0, 1.0, 0.5]), True, N=2)
    std = P.model.compile()
    lb, ub = std.lb.copy(), std.ub.copy()
    j = int(P.horizon.x.idx.reshape(-1)[0])
    lb[j] = ub[j] = std.lb[j] + 0.3  # x0 was compiled fixed: its big-M rows are not valid elsewhere
    with pytest.raises(ModelError):
        Session(std).solve(lb, ub)


def test_session_follows_relinearised_ticks():
    """The controller's tick: the one-step MIQP rebuilt at each new state (new dynamics rows,
    sides, big-M and bounds, same structure) re-solved in one Session, against fresh solves."""
    from contactmip.mip import ModelError
    from contactmip.mip.bnb import Session

    rng = np.random.default_rng(11)
    for frictionless in (True, False):
        ses = None
        for _ in range(12):
            std = one_step(draw_state(rng), frictionless).model.compile()
            ses = ses or Session(std)
            r = ses.solve(std=std, gap=1e-6)
            ref = solve(std, "scip", gap=1e-6, time_limit=30)
            assert r.status == ref.status == "optimal"
            within(r, ref, 1e-4)
            assert r.check().ok and r.bound <= ref.objective + 1e-6 * (1 + abs(ref.objective))
    other = one_step(draw_state(rng), True, N=2).model.compile()
    with pytest.raises(ModelError):
        ses.solve(std=other)


def test_no_qp_starts_after_the_deadline(monkeypatch):
    """A fake clock that moves only while a node QP is solved (1 s each): with a 4.5 s limit no
    QP may start after the deadline (strong branching, re-centring, heuristics and the HiGHS
    second opinion all check it), and the time-limit answer is a valid [bound, objective]."""
    import contactmip.mip.bnb.nodeqp as nodeqp
    import contactmip.mip.bnb.search as search

    inst = cartpole_frictionless_instance(np.random.default_rng(8))
    std = inst.model.compile()
    clock = {"t": 0.0}
    starts = []
    solve_qp = nodeqp.SparseDualEngine.solve

    def slow(self, *args):
        starts.append(clock["t"])
        clock["t"] += 1.0
        return solve_qp(self, *args)

    monkeypatch.setattr(nodeqp.SparseDualEngine, "solve", slow)
    monkeypatch.setitem(search.CLOCKS, "wall", lambda: clock["t"])  # the search's clock
    r = solve(std, "bnb", gap=1e-6, time_limit=4.5, warm_start=inst.warm_start)
    assert r.status == "time_limit" and r.check().ok
    assert max(starts) < 4.5, starts
    assert np.isfinite(r.bound) and r.bound <= r.objective


def test_warm_started_gap_stops_and_limits_keep_a_true_bound():
    """Warm starts (the LQR rollout, a 30 % answer, its binaries alone, every binary off) with
    gaps up to 30 % (proven at the root with the start as incumbent), dives, node and time
    limits: every bound stays at or below the reference optimum (SCIP to 1e-6) and every
    incumbent above it."""
    inst = cartpole_frictionless_instance(np.random.default_rng(22))
    std = inst.model.compile()
    ref = solve(std, "scip", gap=1e-6, time_limit=120, warm_start=inst.warm_start)
    assert ref.status == "optimal"
    # the two solvers' feasibility tolerances: 1e-5 of the cost apart (seen: 2e-6)
    opt_hi, opt_lo = ref.objective * (1 + 1e-6), ref.bound - 1e-5 * abs(ref.bound)
    first = solve(std, "bnb", gap=0.3, warm_start=inst.warm_start)
    z = next(v for v in inst.warm_start if std.integer[v.idx].all())
    starts = [inst.warm_start, first, {z: first.value(z)}, {z: np.zeros(z.shape)}]
    ends = set()
    for ws in starts:
        for gap, limit, settings in [(0.3, None, {}), (0.05, None, {"plunge": 1.0}),
                                     (1e-3, None, {"node_limit": 3}), (1e-3, 0.05, {})]:
            r = solve(std, "bnb", gap=gap, time_limit=limit, warm_start=ws, settings=settings)
            ends.add(r.stats["end"])
            assert r.status != "error", r.message
            assert r.bound <= opt_hi, (gap, limit, settings, r.bound, ref.objective)
            assert all(b <= opt_hi for _, b, _ in r.trace)
            if r.x is not None:
                assert r.objective >= opt_lo and r.check().ok
    assert {"gap", "nodes", "time"} <= ends


@pytest.mark.parametrize("method", ["sos", "cuts"])
def test_short_uav_moves_are_proven(method):
    """One region, a short move (cost ~1e-5): the plan is the straight line split evenly over
    the pieces, cost 0.01 |goal - start|^2 / N (unit pieces, velocity cost); bnb must prove it
    within 1 % (it ended "tree exhausted at gap 1.00e+00" when node solves stopped at an
    absolute 1e-3), with a zero-width region beside it, apart or on the boundary, too."""
    from contactmip.geometry import Polytope
    from contactmip.uav import BoundaryConditions, PlannerOptions, plan

    A = np.vstack([np.eye(2), -np.eye(2)])
    box = Polytope(A, np.array([1.0, 1.0, 0.0, 0.0]))
    extras = [[], [Polytope(A, np.array([3.0, 5.0, -2.0, -5.0]))],      # a segment far away
              [Polytope(A, np.array([1.0, 1.0, -1.0, 0.0]))]]           # the edge x = 1
    rng = np.random.default_rng(5)
    moves = [(np.array([0.5, 0.5]), np.array([0.6, 0.6]))] + [
        (s, s + rng.uniform(-0.2, 0.2, 2)) for s in rng.uniform(0.3, 0.7, (3, 2))]
    for start, goal in moves:
        opt = 0.01 * np.sum((goal - start) ** 2) / 6
        for extra in extras:
            r = plan([box] + extra, BoundaryConditions(start, goal),
                     PlannerOptions(degree=1, method=method))
            assert r.status == "optimal", r.message
            assert r.bound <= opt * (1 + 1e-6) and opt * (1 - 1e-6) <= r.objective <= opt * 1.01


def test_session_proves_a_humanoid_one_step_tick_with_a_tiny_optimum():
    """The humanoid's one-step MIQP at a pushed standing state (optimum ~6.6e-4, so the
    absolute gap floor 1e-6 is what must be proven): a Session started from the simulated step
    proves it. It used to end "tree exhausted" at a gap of 1e-2 or so, its start repaired only
    after the root and leaves closed with bounds within the tolerance of an earlier, 55.8
    incumbent. The bound is at most SCIP's optimum (solved to 1e-9)."""
    from contactmip.contact import humanoid, lqr
    from contactmip.lvis.onestep import OneStepMIQP
    from contactmip.mip.bnb import Session

    cm = humanoid()
    L = lqr(cm)
    j = cm.robot.joint_index
    x = cm.x_star.copy()
    x[cm.n + j("base_y")], x[cm.n + j("base_theta")] = 0.2932730152675469, 1.1336948935041056
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    ctl = OneStepMIQP(cm)
    std = ctl.model(x, W, cm.R, g)
    start = ctl._simulated_start(std, x, g, cm.u_star)
    assert start is not None
    r = Session(std).solve(gap=1e-6, warm_start=start)
    assert r.status == "optimal", r.message
    assert r.check().ok and r.objective <= std.objective(start) + 1e-12
    ref = solve(std, "scip", gap=1e-9, time_limit=120)
    assert ref.status == "optimal"
    assert r.bound <= ref.objective + 1e-9 and r.objective - ref.objective <= 1e-6 + 1e-9
