"""bnb on the project's cart-pole hybrid MPC MIQPs (contactmip.contact via
contactmip.lvis.trajopt) against SCIP and (where its licence admits the model) Gurobi; warm
starts (full, binaries only, shifted plans), the anytime trace and Session re-solves."""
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
    assert r.status == "optimal" and r.check()["ok"]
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
    assert r.status == "optimal" and r.check()["ok"]
    within(r, ref, 1e-4)


def test_warm_starts_full_binaries_only_and_shifted():
    P, r = feasible_state(3, 8)
    z = P.horizon.z
    full = solve(P.model, "bnb", gap=1e-3, warm_start=r)
    assert full.warm_start == "accepted" and full.objective <= r.objective + 1e-6
    zs = r.value(z)
    part = solve(P.model, "bnb", gap=1e-3, warm_start={z: zs})
    assert part.warm_start in ("accepted", "rejected") and part.check()["ok"]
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
        assert r.check()["ok"] and r.objective >= ref.bound - 1e-6 * abs(ref.bound)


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
            assert r.check()["ok"] and (r.x[idx] <= ub[idx] + 1e-9).all()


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
            assert r.check()["ok"] and r.bound <= ref.objective + 1e-6 * (1 + abs(ref.objective))
    other = one_step(draw_state(rng), True, N=2).model.compile()
    with pytest.raises(ModelError):
        ses.solve(std=other)


def test_no_qp_starts_after_the_deadline(monkeypatch):
    """A fake clock that moves only while a node QP is solved (1 s each): with a 4.5 s limit no
    QP may start after the deadline (strong branching, re-centring, heuristics and the HiGHS
    second opinion all check it), and the time-limit answer is a valid [bound, objective]."""
    import contactmip.mip.bnb.nodeqp as nodeqp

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
    monkeypatch.setattr(nodeqp.time, "perf_counter", lambda: clock["t"])
    r = solve(std, "bnb", gap=1e-6, time_limit=4.5, warm_start=inst.warm_start)
    assert r.status == "time_limit" and r.check()["ok"]
    assert max(starts) < 4.5, starts
    assert np.isfinite(r.bound) and r.bound <= r.objective
