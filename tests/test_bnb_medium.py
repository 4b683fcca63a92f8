"""bnb on cart-pole-between-walls hybrid MPC MIQPs against SCIP and (where its licence admits
the model) Gurobi; warm starts (full, binaries only, shifted plans) and the anytime trace."""
import numpy as np
import pytest

from bench.bnb.instances import cartpole_mpc, cartpole_states
from contactmip.mip import BackendUnavailable, backend_available, solve
from contactmip.mip.bnb.heuristics import shift_plan


def within(r, ref, gap):
    """Both results are proven within ``gap``: their intervals must overlap."""
    assert r.bound <= ref.objective + 1e-6 * abs(ref.objective)
    assert ref.bound <= r.objective + 1e-6 * abs(r.objective)
    assert r.objective <= ref.objective * (1 + gap) + 1e-6


def feasible_state(seed, N):
    for x0 in cartpole_states(30, seed=seed):
        m, v = cartpole_mpc(x0, N)
        r = solve(m, "bnb", gap=1e-2, time_limit=30)
        if r.status == "optimal":
            return m, v, r
    raise AssertionError("no feasible initial state")


def test_short_horizon_against_scip():
    m, v, r = feasible_state(1, 6)
    ref = solve(m, "scip", gap=1e-6, time_limit=60)
    assert ref.status == "optimal"
    r = solve(m, "bnb", gap=1e-6, time_limit=60)
    assert r.status == "optimal" and r.check()["ok"]
    within(r, ref, 1e-5)
    ts, bs, objs = np.array(r.trace).T
    assert (np.diff(ts) >= 0).all() and (objs[1:] <= objs[:-1]).all()
    assert (bs <= ref.objective * (1 + 1e-6) + 1e-9).all()


@pytest.mark.skipif(not backend_available("gurobi"), reason="gurobi not installed")
def test_horizon_ten_against_gurobi():
    m, v, _ = feasible_state(2, 10)
    try:
        ref = solve(m, "gurobi", gap=1e-6, time_limit=60)
    except BackendUnavailable:
        pytest.skip("model beyond the gurobi pip licence")
    r = solve(m, "bnb", gap=1e-4, time_limit=60)
    assert r.status == "optimal" and r.check()["ok"]
    within(r, ref, 1e-4)


def test_warm_starts_full_binaries_only_and_shifted():
    m, v, r = feasible_state(3, 8)
    full = solve(m, "bnb", gap=1e-3, warm_start=r)
    assert full.warm_start == "accepted" and full.objective <= r.objective + 1e-6
    zs = r.value(v["z"])
    part = solve(m, "bnb", gap=1e-3, warm_start={v["z"]: zs})
    assert part.warm_start in ("accepted", "rejected") and part.check()["ok"]
    assert abs(part.objective - r.objective) <= 1e-3 * r.objective + 1e-6
    shifted = shift_plan(zs)
    assert shifted.shape == zs.shape and (shifted[:-1] == zs[1:]).all() and (shifted[-1] == zs[-1]).all()
    # next problem of a receding-horizon sequence, warm-started with the shifted plan
    x1 = r.value(v["x"])[1]
    m2, v2 = cartpole_mpc(x1, 8)
    nxt = solve(m2, "bnb", gap=1e-3, warm_start={v2["z"]: shifted}, time_limit=30)
    ref = solve(m2, "scip", gap=1e-3, time_limit=60)
    within(nxt, ref, 2e-3)


def test_time_limit_returns_certified_pair():
    m, v, _ = feasible_state(4, 20)
    r = solve(m, "bnb", gap=0.0, time_limit=0.3)
    ref = solve(m, "scip", gap=1e-4, time_limit=60)
    assert r.status in ("time_limit", "optimal")
    assert r.bound <= ref.objective * (1 + 1e-6)
    if r.x is not None:
        assert r.check()["ok"] and r.objective >= ref.bound - 1e-6 * ref.bound


def test_session_resolves_with_new_initial_states():
    from contactmip.mip.bnb import Session

    m, v = cartpole_mpc(None, 3)
    std = m.compile()
    ses = Session(std)
    idx = v["x"][0].idx.reshape(-1)
    for x0 in cartpole_states(6, seed=9):
        lb, ub = std.lb.copy(), std.ub.copy()
        lb[idx] = ub[idx] = x0
        r = ses.solve(lb, ub, gap=1e-6)
        ref = solve(cartpole_mpc(x0, 3)[0], "scip", gap=1e-5, time_limit=30)
        assert r.status == ref.status
        if ref.status == "optimal":
            within(r, ref, 1e-4)
            assert r.check()["ok"] and np.allclose(r.x[idx], x0)


def test_session_rejects_bounds_outside_the_compiled_model():
    from contactmip.mip import ModelError
    from contactmip.mip.bnb import Session

    std = cartpole_mpc(np.zeros(4), 2)[0].compile()
    lb, ub = std.lb.copy(), std.ub.copy()
    lb[0] = ub[0] = 0.3  # x0 was compiled fixed at 0: its big-M rows are not valid elsewhere
    with pytest.raises(ModelError):
        Session(std).solve(lb, ub)
