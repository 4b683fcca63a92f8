"""add_horizon(mode_rows=True): the contact-mode rows at every step keep the horizon's optimum.

Checked independently of the rows' derivation (``contact.modes``): on cart-pole horizons of 2-3
steps near a wall, the optimum over the binary combinations the rows keep (enumerated, one QP
each) equals SCIP's optimum of the model without them to a 1e-7 gap; bnb and SCIP, cold and
warm-started, reach it with the rows and never report a bound above it; the unrestricted
optimum's point, mapped by ``canonical`` step by step, is a point of the model with the rows at
the same cost; and LQR rollouts (Lemke steps) with canonical binaries are feasible points of it.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from contactmip.contact import CartPoleConfig, Simulator, cartpole, humanoid, lqr, to_vector
from contactmip.contact.modes import canonical, friction_groups, mode_cuts
from contactmip.lvis.trajopt import build_trajopt
from contactmip.mip import backend_available, solve
from contactmip.mip.convex import solve_relaxation

# near the right wall, pole moving into it; near the left, moving away; mid-track, pushed right
STATES = [np.array([1.0, np.arcsin(0.4995), 1.0, 1.0]), np.array([-1.0, -np.arcsin(0.499), -0.5, -2.0]),
          np.array([0.0, 0.2, 3.0, 6.0])]
TOL = 1e-6


@pytest.fixture(scope="module")
def cm():
    return cartpole(CartPoleConfig())


@pytest.fixture(scope="module")
def ctrl(cm):
    return lqr(cm)


def kept_combinations(lcs):
    """Every binary vector of one step that satisfies the mode rows."""
    C, lo, hi = mode_cuts(lcs)
    out = []
    for bits in itertools.product((0.0, 1.0), repeat=lcs.nf):
        r = C @ np.array(bits)
        if ((r >= lo - 1e-12) & (r <= hi + 1e-12)).all():
            out.append(bits)
    return out


def exact(std, backend, warm=None):
    """To a 1e-7 relative gap (SCIP stalls near 2e-9 on some of these in its numerics, and bnb
    exhausts its tree near 1.5e-8)."""
    return solve(std, backend, gap=1e-7, time_limit=120, warm_start=warm)


def canonical_point(to, x):
    """``x`` (a point of the model without the rows) with each step's forces and binaries
    replaced by ``canonical``'s."""
    hz, lcs, out = to.horizon, to.horizon.lcs, x.copy()
    for k in range(hz.N):
        w = x[hz.w.idx[k]]
        wc, zc = canonical(lcs, w, lcs.gaps(x[hz.x.idx[k + 1]], w))
        out[hz.w.idx[k]], out[hz.z.idx[k]] = wc, zc
    return out


def test_rows_are_added_per_step(cm):
    plain = build_trajopt(cm, STATES[0], N=3, mode_rows=False).model.compile()
    to = build_trajopt(cm, STATES[0], N=3, mode_rows=True)
    std = to.model.compile()
    C, _, _ = mode_cuts(to.horizon.lcs)
    assert C.shape[0] == 2 * len(friction_groups(to.horizon.lcs)) == 4
    assert std.m == plain.m + 3 * C.shape[0] and std.n == plain.n
    assert build_trajopt(cm, STATES[0], N=3).model.compile().m == std.m  # the cart-pole default


@pytest.mark.skipif(not backend_available("scip"), reason="SCIP is the independent optimum")
@pytest.mark.parametrize("x0", STATES[:2])
def test_enumeration_over_kept_modes_equals_the_unrestricted_optimum(cm, x0):
    N = 2
    plain = build_trajopt(cm, x0, N=N, mode_rows=False)
    to = build_trajopt(cm, x0, N=N, mode_rows=True)
    std0, std = plain.model.compile(), to.model.compile()
    ref = exact(std0, "scip")
    assert ref.status == "optimal"
    z = to.horizon.z.idx
    best, feasible = np.inf, 0
    kept = kept_combinations(to.horizon.lcs)
    assert len(kept) == 25  # 5 Stewart-Trinkle modes per contact, 2 contacts
    for combo in itertools.product(kept, repeat=N):
        fix = {int(j): b for k in range(N) for j, b in zip(z[k], combo[k])}
        sol = solve_relaxation(std, fix=fix)
        if sol.status != "optimal" or max(std.residuals(sol.x).values()) > TOL:
            continue
        feasible += 1
        best = min(best, sol.objective)
    assert feasible >= 2  # more than one mode sequence: not vacuous
    assert best == pytest.approx(ref.objective, rel=1e-7, abs=1e-9)
    # the unrestricted optimum maps onto a point of the rows, same cost
    point = canonical_point(to, ref.x)
    assert max(std.residuals(point).values()) <= TOL
    assert std.objective(point) == pytest.approx(ref.objective, rel=1e-9, abs=1e-9)


@pytest.mark.skipif(not backend_available("scip"), reason="SCIP is the independent optimum")
@pytest.mark.parametrize("x0", STATES)
@pytest.mark.parametrize("N", (2, 3))
def test_solvers_reach_the_same_optimum_with_the_rows(cm, ctrl, x0, N):
    plain = build_trajopt(cm, x0, N=N, lqr_ctrl=ctrl, mode_rows=False)
    ref = exact(plain.model.compile(), "scip")
    assert ref.status == "optimal"
    to = build_trajopt(cm, x0, N=N, lqr_ctrl=ctrl, mode_rows=True)
    std = to.model.compile()
    _, ws, ws_cost, _ = to.best_warm_start({"lqr": ctrl})
    assert ws is not None  # the rollout is a point of the model with the rows
    assert max(std.residuals(to_vector(ws, std.n)).values()) <= TOL
    assert ws_cost >= ref.objective - 1e-9 * (1 + abs(ref.objective))
    for backend in ("scip", "bnb"):
        for warm in (None, ws, to.horizon.binary_assignment(to.simulate(ctrl)[0])):
            r = exact(std, backend, warm)
            assert r.status == "optimal", (backend, r.status)
            assert r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-8)
            assert r.bound <= ref.objective + 1e-6 * (1 + abs(ref.objective))
            assert r.check(tol=1e-4).ok  # the tolerance bench.bnb re-checks with
    # bounds of runs stopped early never exceed the optimum either
    for backend, settings in (("bnb", {"node_limit": 1}), ("scip", {"params": {"limits/nodes": 1}})):
        r = solve(std, backend, gap=1e-9, time_limit=60, warm_start=ws, settings=settings)
        assert r.bound <= ref.objective + 1e-6 * (1 + abs(ref.objective))


@pytest.mark.parametrize("x0", STATES)
def test_lqr_rollouts_are_points_of_the_rows(cm, ctrl, x0):
    """Lemke rollouts of 20 steps: the simulator's own modes break the rows somewhere (else the
    test shows nothing), the canonical ones never, and the cost is the rollout's."""
    to = build_trajopt(cm, x0, lqr_ctrl=ctrl, mode_rows=True)
    std = to.model.compile()
    traj = Simulator(cm, relinearize=False, x_lin=to.x0).rollout(to.x0, ctrl, to.horizon.N)
    values = to.horizon.assignment(traj)
    point = to_vector(values, std.n)
    assert max(std.residuals(point).values()) <= TOL
    assert std.objective(point) == pytest.approx(to.cost(traj.x, traj.u), rel=1e-9, abs=1e-9)
    np.testing.assert_array_equal(values[to.horizon.x], traj.x[: to.horizon.N + 1])
    assert (to.horizon.binary_assignment(traj)[to.horizon.z] == values[to.horizon.z]).all()
    assert (traj.w[:, to.horizon.lcs.slices["cn"]] > 1e-9).any()  # a contact closes


def test_simulator_modes_break_the_rows_somewhere(cm, ctrl):
    """What the rollout test shows is not vacuous: the simulator's own binaries (``LCS.mode``)
    violate the mode rows on some rollout, so ``canonical`` is what makes them fit."""
    broken = 0
    for x0 in STATES:
        to = build_trajopt(cm, x0, lqr_ctrl=ctrl, mode_rows=True)
        traj = Simulator(cm, relinearize=False, x_lin=to.x0).rollout(to.x0, ctrl, to.horizon.N)
        C, lo, hi = mode_cuts(to.horizon.lcs)
        raw = np.asarray(traj.z, float) @ C.T
        broken += int(((raw < lo - 0.5) | (raw > hi + 0.5)).any())
    assert broken >= 1


def test_humanoid_rollout_with_joint_limit_rows():
    """The humanoid's horizon (contacts and joint-limit rows): an LQR rollout from a push, with
    canonical binaries, is a point of the model with the rows."""
    cm = humanoid()
    L = lqr(cm)
    x0 = cm.x_star.copy()
    x0[cm.n:cm.n + 3] = [0.6, 0.0, 1.2]
    to = build_trajopt(cm, x0, lqr_ctrl=L, mode_rows=True)
    std = to.model.compile()
    sim = to.simulate(L)
    assert sim is not None
    traj, values, cost = sim
    point = to_vector(values, std.n)
    assert max(std.residuals(point).values()) <= TOL
    assert std.objective(point) == pytest.approx(cost, rel=1e-9)
    assert (traj.w[:, to.horizon.lcs.slices["cn"]] > 1e-9).any()
