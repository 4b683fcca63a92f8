"""The reachable-set bounds of contact.reach never cut off a feasible point of the horizon MIQP:
rollouts on the optimiser's own linear model (which satisfy its rows) stay inside every
tightened bound and respect every fixed binary, and brute-force enumeration of the binaries
gives the same optimum with and without the tightening, never below its relaxation bound."""
from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np
import pytest

from contactmip.contact import (CartPoleConfig, ContactError, HumanoidConfig, Simulator,
                                StateBoundsError, add_horizon, cartpole, humanoid)
from contactmip.contact.lqr import lqr
from contactmip.contact.reach import FREE, OFF, ON
from contactmip.mip import Model, solve
from contactmip.mip.convex import solve_relaxation

# cart-pole states heading for a wall (tip at x + sin(theta)), one at rest, and one with the tip
# 0.5 mm inside the right wall (the re-linearised plant leaves such states; x0's gaps are free)
CARTPOLE_STATES = [np.array([1.0, 0.3, 2.0, 3.0]), np.array([-0.9, -0.4, -3.0, -2.0]),
                   np.array([0.0, 0.0, 0.5, 0.5]), np.array([1.2, 0.25, 0.0, 0.0]),
                   np.array([1.0, np.arcsin(0.5005), -0.5, -1.0])]


@lru_cache(maxsize=None)
def model(name):
    cm = {"cartpole": lambda: cartpole(CartPoleConfig()),
          "frictionless": lambda: cartpole(CartPoleConfig.frictionless()),
          "humanoid": lambda: humanoid(HumanoidConfig())}[name]()
    return cm, lqr(cm)


def horizon_model(cm, x0, N, **options):
    """Eq. 5.4's cost (stage Q, R; no terminal term) over ``add_horizon`` with ``options``."""
    sim = Simulator(cm, relinearize=False, x_lin=x0)
    m = Model("reach-test", problem_class="contact")
    hz = add_horizon(m, sim.lcs, x0, N, contact_model=cm, **options)
    m.add_cost_squares(hz.x[1:] - cm.x_star, np.tile(np.diag(cm.Q), N))
    m.add_cost_squares(hz.u - cm.u_star, np.tile(np.diag(cm.R), N))
    return m, hz, sim


def rollouts(cm, ctrl, sim, x0, N, rng, count):
    """LQR, zero-input and random-input rollouts of N steps on the linear model."""
    ctrls = [ctrl, lambda x: np.zeros(cm.nu)]
    ctrls += [lambda x: rng.uniform(cm.u_lo, cm.u_hi) for _ in range(count)]
    out = []
    for c in ctrls:
        try:
            out.append(sim.rollout(x0, lambda x: cm.clip_input(c(x)), N))
        except ContactError:
            continue
    return out


def check_inside(hz, traj, tol=1e-7):
    """The trajectory inside the tightened bounds and consistent with each fixed binary."""
    N, R = hz.N, hz.reach
    assert (traj.x[: N + 1] >= R.x_lb - tol).all() and (traj.x[: N + 1] <= R.x_ub + tol).all()
    assert (traj.w[:N] <= R.w_ub + tol).all()
    y = traj.y[:N]
    assert (y >= R.gap_lb - tol).all() and (y <= R.gap_ub + tol).all()
    assert (traj.w[:N][R.z_fixed == OFF] <= tol).all()
    assert (np.abs(y[R.z_fixed == ON]) <= tol).all()
    hz.assignment(traj)  # every value within the model's bounds (raises otherwise)


def in_box(cm, sim, x0, N, traj):
    """Whether the trajectory is a feasible point of the untightened MIQP (inside its boxes)."""
    _, hz_box, _ = horizon_model(cm, x0, N, bounds="box")
    try:
        hz_box.assignment(traj)
    except StateBoundsError:
        return False
    return True


@pytest.mark.parametrize("name", ["cartpole", "frictionless"])
def test_rollouts_stay_inside_cartpole(name):
    cm, ctrl = model(name)
    rng = np.random.default_rng(0)
    checked = fixed = 0
    for x0 in CARTPOLE_STATES:
        m, hz, sim = horizon_model(cm, x0, cm.horizon, bounds="reach", gap_vars=True)
        fixed += hz.reach.fixed
        for traj in rollouts(cm, ctrl, sim, x0, hz.N, rng, 8):
            if in_box(cm, sim, x0, hz.N, traj):
                check_inside(hz, traj)
                checked += 1
    assert checked >= 8 and fixed > 0


def test_rollouts_stay_inside_humanoid():
    cm, ctrl = model("humanoid")
    rng = np.random.default_rng(1)
    x0 = cm.x_star.copy()
    x0[cm.n:] += 0.6 * rng.standard_normal(cm.n)
    m, hz, sim = horizon_model(cm, x0, 4, bounds="reach")
    assert hz.reach.fixed >= 4 * 6  # the base-limit pairs cannot close within the horizon
    checked = 0
    for traj in rollouts(cm, ctrl, sim, x0, hz.N, rng, 4):
        if in_box(cm, sim, x0, hz.N, traj):
            check_inside(hz, traj)
            checked += 1
    assert checked >= 2


def enumerate_optimum(std, z_cols):
    """min over every assignment of the binaries of the QP with them fixed."""
    best, argbest = np.inf, None
    for bits in itertools.product((0.0, 1.0), repeat=z_cols.size):
        sol = solve_relaxation(std, fix=dict(zip(z_cols.tolist(), bits)))
        if sol.status == "optimal" and std.satisfied(sol.x, 1e-5) and sol.objective < best:
            best, argbest = sol.objective, np.array(bits)
    return best, argbest


@pytest.mark.parametrize("name,N,x0", [("frictionless", 4, CARTPOLE_STATES[0]),
                                       ("frictionless", 4, CARTPOLE_STATES[1]),
                                       ("cartpole", 1, CARTPOLE_STATES[3])])
def test_bruteforce_same_optimum(name, N, x0):
    cm, _ = model(name)
    results = {}
    for label, opts in (("box", {"bounds": "box"}), ("reach", {"bounds": "reach"}),
                        ("gaps", {"bounds": "reach", "gap_vars": True})):
        m, hz, _ = horizon_model(cm, x0, N, **opts)
        std = m.compile()
        opt, bits = enumerate_optimum(std, hz.z.idx.reshape(-1))
        root = solve_relaxation(std)
        r = solve(std, "scip", gap=1e-7, time_limit=60)
        results[label] = (opt, bits, root.objective, r.bound)
    opt_box = results["box"][0]
    assert np.isfinite(opt_box)
    for label, (opt, bits, root, bound) in results.items():
        assert opt == pytest.approx(opt_box, rel=1e-5, abs=1e-6), label
        assert root <= opt_box + 1e-6 * (1 + opt_box), label       # (c) root bound
        assert bound <= opt_box + 1e-5 * (1 + opt_box), label      # (c) SCIP's bound


def test_bruteforce_cases_exercise_contacts():
    """The brute-force cases above are not vacuous: an optimal mode closes a contact, and the
    tightening fixes binaries there."""
    cm, _ = model("frictionless")
    m, hz, _ = horizon_model(cm, CARTPOLE_STATES[0], 4, bounds="reach")
    std = m.compile()
    _, bits = enumerate_optimum(std, hz.z.idx.reshape(-1))
    assert bits.any()
    assert hz.reach.fixed > 0 and (hz.reach.z_fixed == FREE).any()


def test_bad_options():
    cm, _ = model("frictionless")
    sim = Simulator(cm, relinearize=False, x_lin=CARTPOLE_STATES[2])
    with pytest.raises(ContactError, match="bounds must be one of"):
        add_horizon(Model(), sim.lcs, CARTPOLE_STATES[2], 2, contact_model=cm, bounds="tight")
    with pytest.raises(ContactError, match="gap_vars needs"):
        add_horizon(Model(), sim.lcs, CARTPOLE_STATES[2], 2, contact_model=cm, gap_vars=True)
