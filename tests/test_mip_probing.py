"""Probing and big-M coefficient tightening (contactmip.mip.probing) never cut off a feasible
point: every feasible binary assignment's QP point of the original model (brute force) stays
feasible with the same cost, simulated trajectories (which satisfy the contact rows exactly)
stay feasible, and bounds on the probed model never exceed the enumerated optimum (the
relaxation, bnb cold and warm)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from bench.bnb.instances import random_miqp
from contactmip.contact import ContactError, StateBoundsError
from contactmip.contact.horizon import to_vector
from contactmip.mip import Model, solve
from contactmip.mip.convex import solve_relaxation
from contactmip.mip.probing import probe, tighten_coefficients
from contactmip.mip.tighten import InfeasibleBounds

from test_contact_reach import CARTPOLE_STATES, horizon_model, model, rollouts


def feasible_points(std):
    """(bits, point, cost) of every binary assignment whose QP is feasible."""
    ints = np.flatnonzero(std.integer)
    out = []
    for bits in itertools.product((0.0, 1.0), repeat=ints.size):
        if (np.array(bits) < std.lb[ints]).any() or (np.array(bits) > std.ub[ints]).any():
            continue
        sol = solve_relaxation(std, fix=dict(zip(ints.tolist(), bits)))
        if sol.status == "optimal" and std.satisfied(sol.x, 1e-6):
            out.append((np.array(bits), sol.x, sol.objective))
    return out


def check_probed(std, probed, z=None):
    """Every feasible point of ``std`` is feasible for ``probed`` at the same cost, and the
    probed model's bounds (relaxation, bnb cold and warm-started) stay below the optimum."""
    pts = feasible_points(std)
    assert pts, "the brute-force case has no feasible point"
    opt = min(c for _, _, c in pts)
    for bits, x, cost in pts:
        assert probed.satisfied(x, 1e-6), f"probing cut off the feasible assignment {bits}"
        assert probed.objective(x) == pytest.approx(cost, rel=1e-9, abs=1e-9)
    tol = 1e-6 * (1 + abs(opt))
    assert solve_relaxation(probed).objective <= opt + tol
    best = min(pts, key=lambda t: t[2])[1]
    for ws in (None, best):
        r = solve(probed, "bnb", gap=1e-6, warm_start=ws)
        assert r.bound <= opt + tol and r.objective == pytest.approx(opt, rel=1e-5, abs=1e-6)
    return opt


@pytest.mark.parametrize("seed", range(6))
def test_random_miqps_keep_every_feasible_point(seed):
    m, _, _ = random_miqp(np.random.default_rng(500 + seed))
    std = m.compile()
    check_probed(std, probe(std).std)


@pytest.mark.parametrize("name,N,x0", [("frictionless", 4, CARTPOLE_STATES[0]),
                                       ("frictionless", 4, CARTPOLE_STATES[1]),
                                       ("cartpole", 1, CARTPOLE_STATES[3])])
def test_contact_miqps_keep_every_feasible_point(name, N, x0):
    cm, _ = model(name)
    m, hz, _ = horizon_model(cm, x0, N)
    std = m.compile()
    P = probe(std)
    assert P.coefficients > 0  # the big-M rows were re-derived: the case is not vacuous
    check_probed(std, P.std)


@pytest.mark.parametrize("name", ["cartpole", "humanoid"])
def test_simulated_trajectories_stay_feasible(name):
    cm, ctrl = model(name)
    rng = np.random.default_rng(7)
    if name == "cartpole":
        x0s, N = CARTPOLE_STATES[:3], cm.horizon
    else:
        x0s, N = [cm.x_star + np.concatenate([np.zeros(cm.n), 0.6 * rng.standard_normal(cm.n)])], 5
    checked = 0
    for x0 in x0s:
        m, hz, sim = horizon_model(cm, x0, N)
        std = m.compile()
        P = probe(std)
        assert P.std.A.shape == std.A.shape
        for traj in rollouts(cm, ctrl, sim, x0, N, rng, 4):
            try:
                x = to_vector(hz.assignment(traj), std.n)
            except (StateBoundsError, ContactError):
                continue  # outside the MIQP's own boxes: not one of its feasible points
            assert std.satisfied(x, 1e-6)
            assert P.std.satisfied(x, 1e-6), "probing cut off a simulated trajectory"
            checked += 1
    assert checked >= 2


def test_coefficient_tightening_is_exact_on_the_box():
    """x in [0, 1]: x <= 5 (1 - z) becomes x <= 1 - z'... i.e. M = 1; x <= 3 z becomes M = 1;
    a row with two binaries is left alone; at z = 0 and z = 1 the rows admit the same x."""
    m = Model("coef")
    x = m.add_vars(1, lb=0.0, ub=1.0, name="x")
    z = m.add_vars(3, kind="binary", name="z")
    m.add(x[0] + 5 * z[0] <= 5.0, "a")
    m.add(x[0] - 3 * z[1] <= 0.0, "b")
    m.add(x[0] + z[1] + z[2] <= 2.0, "c")
    std = m.compile()
    A, lo, hi, count = tighten_coefficients(std.A, std.lo, std.hi, std.lb, std.ub,
                                            np.flatnonzero(std.integer), std.integer)
    assert count == 2
    rows = A.toarray()
    assert rows[0, 1] == pytest.approx(1.0, abs=1e-8) and hi[0] == pytest.approx(1.0, abs=1e-8)
    assert rows[1, 2] == pytest.approx(-1.0, abs=1e-8) and hi[1] == 0.0
    np.testing.assert_array_equal(rows[2], std.A.toarray()[2])
    for xv, zv in itertools.product(np.linspace(0, 1, 11), itertools.product((0, 1), repeat=3)):
        p = np.array([xv, *zv], float)
        before = (std.A @ p <= std.hi + 1e-12).all()
        after = (A @ p <= hi + 1e-9).all()
        assert before == after


def test_probing_fixes_and_detects_infeasibility():
    """x + y >= 1 with x, y <= z: propagation alone leaves z free, the probe z = 0 empties the
    box, so z = 1; with x + y + z <= 1.5 also z = 1 is infeasible: both sides, an error."""
    m = Model("fix")
    x = m.add_vars(2, lb=0.0, ub=1.0, name="x")
    z = m.add_vars(1, kind="binary", name="z")
    m.add(x[0] + x[1] >= 1.0, "sum")
    m.add(x[0] - z[0] <= 0.0, "x0<=z")
    m.add(x[1] - z[0] <= 0.0, "x1<=z")
    P = probe(m.compile())
    assert P.fixed == 1 and P.std.lb[2] == 1.0
    m.add(x[0] + x[1] + z[0] <= 1.5, "cap")
    with pytest.raises(InfeasibleBounds, match="infeasible at 0 and at 1"):
        probe(m.compile())


@pytest.mark.parametrize("x0", [CARTPOLE_STATES[0], CARTPOLE_STATES[4]])
def test_medium_contact_miqp_same_optimum_as_scip(x0):
    """Cart-pole with friction, horizon 6 (48 binaries): SCIP on the original to a 1e-7 gap;
    on the probed model bnb (cold and warm from SCIP's point) and SCIP find the same optimum
    and no bound above it."""
    cm, _ = model("cartpole")
    m, _, _ = horizon_model(cm, x0, 6)
    std = m.compile()
    ref = solve(std, "scip", gap=1e-7, time_limit=120)
    assert ref.status == "optimal"
    probed = probe(std).std
    assert probed.satisfied(ref.x, 1e-6)
    tol = 1e-5 * (1 + abs(ref.objective))
    for backend, ws in (("bnb", None), ("bnb", ref.x), ("scip", None)):
        r = solve(probed, backend, gap=1e-6, time_limit=120, warm_start=ws)
        assert r.status == "optimal", (backend, r.status)
        assert r.bound <= ref.objective + tol, backend
        assert r.objective == pytest.approx(ref.objective, rel=1e-4, abs=1e-5), backend


def test_compile_probe_is_propagate_then_probing_and_keeps_the_optimum():
    """``compile("probe")``: the probed model of a small contact MIQP has the same optimum as
    the untightened one (bnb to a tight gap on both), boxes no wider than propagation's."""
    from contactmip.contact import CartPoleConfig, add_horizon, cartpole
    from contactmip.mip import Model, solve

    cm = cartpole(CartPoleConfig())
    x0 = cm.x_star.copy()
    x0[2], x0[3] = 3.0, 1.0
    m = Model("probe", problem_class="contact")
    hz = add_horizon(m, cm.lcs(x0), x0, 4, contact_model=cm)
    for k in range(1, 5):
        m.add_cost_quadform(hz.x[k] - cm.x_star, cm.Q)
    prop, probed = m.compile("propagate"), m.compile("probe")
    assert probed.bigm.tighten == "probe"
    assert (probed.lb >= prop.lb - 1e-12).all() and (probed.ub <= prop.ub + 1e-12).all()
    a = solve(m.compile(), "bnb", gap=1e-9)
    b = solve(probed, "bnb", gap=1e-9)
    assert a.status == b.status == "optimal"
    assert abs(a.objective - b.objective) <= 1e-6 * max(1.0, abs(a.objective))
