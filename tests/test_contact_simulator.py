"""The LCP simulator re-checked step by step, and its trajectories accepted by the MIQP rows."""
import numpy as np
import pytest

from contactmip.contact import (CartPoleConfig, HumanoidConfig, InputLimitError, InvalidStateError,
                                PenetrationError, Simulator, StateBoundsError, add_horizon,
                                cartpole, humanoid, to_vector)
from contactmip.contact.lqr import lqr
from contactmip.mip.model import Model


@pytest.fixture(scope="module")
def cp():
    return cartpole()


@pytest.fixture(scope="module")
def hm():
    return humanoid()


def thrown_at_wall(cm, steps=100, dt=0.01):
    return Simulator(cm, dt=dt).rollout(np.array([0.0, 0.0, 4.0, 1.0]), None, steps)


def recheck_steps(cm, traj, relinearize):
    """Rebuild each step's LCS independently and check dynamics and complementarity."""
    lcs = None if relinearize else cm.lcs(traj.x[0], traj.dt)
    worst = 0.0
    for k in range(len(traj)):
        L = cm.lcs(traj.x[k], traj.dt) if relinearize else lcs
        res = L.dynamics_residual(traj.x[k], traj.u[k], traj.x[k + 1], traj.w[k])
        y = L.gaps(traj.x[k + 1], traj.w[k])
        w = traj.w[k]
        worst = max(worst, np.abs(res).max(), -w.min(), -y.min(), np.abs(w * y).max())
    return worst


@pytest.mark.parametrize("relinearize", [True, False])
def test_complementarity_and_dynamics_hold_at_every_step(cp, relinearize):
    x0 = np.array([0.5, 0.2, 3.0, 1.5])
    traj = Simulator(cp, dt=0.025, relinearize=relinearize).rollout(x0, lqr(cp), 40)
    assert traj.normal_forces().max() > 1.0  # the pole does hit a wall
    report = traj.verify()
    assert report.ok and max(c.value for c in report.checks) < 1e-9
    assert recheck_steps(cp, traj, relinearize) < 1e-8



def test_verify_reports_each_broken_condition_with_its_worst_value(cp):
    traj = Simulator(cp, dt=0.025).rollout(np.array([0.5, 0.2, 3.0, 1.5]), lqr(cp), 40)
    traj.w[3, 0], traj.y[7, 1] = -0.25, -0.125       # a pulling force; a step inside a wall
    report = traj.verify(tol=1e-6)
    assert report.failures[:2] == ["force", "gap"]
    assert report["force"].value == 0.25 and report["gap"].value == 0.125
    assert report["force"].limit == 1e-6

def test_humanoid_steps_satisfy_complementarity(hm):
    x0 = hm.x_star.copy()
    x0[hm.n] = 0.8  # lateral push toward the wall
    traj = Simulator(hm, dt=0.01).rollout(x0, lqr(hm), 60)
    assert recheck_steps(hm, traj, True) < 1e-8
    assert traj.normal_forces()[:, 1:3].min() >= 0


def test_no_penetration_beyond_tolerance(cp):
    fixed = Simulator(cp, dt=0.025, relinearize=False).rollout(np.array([0.5, 0.2, 3.0, 1.5]), None, 20)
    L = cp.lcs(fixed.x[0], 0.025)
    lin_gaps = np.array([L.gaps(x, np.zeros(L.nf))[L.slices["cn"]] for x in fixed.x])
    assert lin_gaps.min() > -1e-9  # the optimiser's model: exactly non-penetrating
    # the re-linearised plant linearises the gap over one step; the tip moves on a circle of
    # radius l = 1 m, so the error is at most l (h thetadot)^2 / 2 (measured: 5.9 mm at 40 Hz,
    # 1.0 mm at 100 Hz for this throw)
    for dt in (0.025, 0.01):
        real = thrown_at_wall(cp, int(1.5 / dt), dt)
        bound = 0.5 * (dt * np.abs(real.x[:, 3]).max()) ** 2
        assert min(cp.gaps(x).min() for x in real.x) > -bound


def test_energy_does_not_grow_through_frictional_contact(cp):
    traj = thrown_at_wall(cp, 100)
    E = np.array([cp.energy(x) for x in traj.x])
    contact = np.flatnonzero(traj.w[:, traj.slices["cn"]].max(1) > 1e-9)
    assert contact.size > 10
    # each contact step: no gain beyond the integrator's own drift (measured < 5e-4 E0)
    assert np.diff(E)[contact].max() < 1e-3 * E[0]
    # over the whole contact episode energy is lost (inelastic impact and friction)
    assert E[contact[-1] + 1] < E[contact[0]] - 0.1 * E[0]
    assert E.max() <= E[0] * (1 + 1e-3)


def test_friction_obeys_the_coulomb_cone_sticking_and_sliding(cp):
    """Re-derived from the state: tangential tip speed after the step, and the friction force."""
    modes = set()
    for th, u in ((0.2, 20.0), (0.1, 0.0), (0.6, 2.0)):
        x0 = np.array([1.5 - np.sin(th) - 1e-4, th, 0.5 if u == 0 else 0.0, 0.0])
        traj = Simulator(cp, dt=0.01).rollout(x0, lambda x, u=u: np.array([u]), 50)
        s = traj.slices
        for k in np.flatnonzero(traj.w[:, s["cn"]].max(1) > 1e-9):
            c = int(np.argmax(traj.w[k, s["cn"]]))
            surf = cp.contacts[c].surface
            J = cp.robot.point_jacobians(traj.x[k][:2], ["pole_tip"])[0]
            vt = surf.tangent @ J @ traj.x[k + 1][2:]
            cn = traj.w[k, s["cn"]][c]
            ft = traj.w[k, s["beta"]][2 * c] - traj.w[k, s["beta"]][2 * c + 1]
            assert abs(ft) <= surf.mu * cn + 1e-9
            if abs(vt) > 1e-7:  # sliding: friction at the cone's edge, opposing the motion
                assert abs(ft) == pytest.approx(surf.mu * cn, abs=1e-8)
                assert np.sign(ft) == -np.sign(vt)
                modes.add("slide")
            else:
                modes.add("stick")
    assert modes == {"stick", "slide"}


def test_pole_thrown_at_wall_stops_against_it(cp):
    traj = thrown_at_wall(cp, 100)
    s = traj.slices
    k = int(np.flatnonzero(traj.w[:, s["cn"]][:, 1] > 1e-9)[0])  # first impact, right wall
    J = cp.robot.point_jacobians(traj.x[k][:2], ["pole_tip"])[0]
    vn_before = cp.contacts[1].surface.normal @ J @ traj.x[k][2:]
    vn_after = cp.contacts[1].surface.normal @ J @ traj.x[k + 1][2:]
    assert vn_before < -1.0  # approaching the wall fast
    phi = cp.gaps(traj.x[k])[1]
    assert vn_after == pytest.approx(-phi / traj.dt, abs=1e-8)  # gap closed exactly, no rebound


@pytest.mark.parametrize("which", ["cartpole", "cartpole-frictionless", "humanoid", "humanoid-all"])
def test_miqp_rows_accept_the_fixed_linearisation_trajectory(cp, hm, which):
    cm = {"cartpole": cp, "cartpole-frictionless": cartpole(CartPoleConfig.frictionless()),
          "humanoid": hm, "humanoid-all": humanoid(HumanoidConfig(contacts="all"))}[which]
    if which == "cartpole-frictionless":  # only the two normal pairs are left
        assert cm.lcs(cm.x_star, cm.dt).pair_names == ["cn[pole_tip-left_wall]",
                                                       "cn[pole_tip-right_wall]"]
    x0 = {"cartpole": np.array([0.3, 0.15, 2.0, 1.0]),  # tip reaches the right wall in N steps
          "cartpole-frictionless": np.array([1.2, 0.2, 2.0, 1.0])}.get(which, cm.x_star.copy())
    if not which.startswith("cartpole"):
        x0[cm.n], x0[cm.n + 2] = 0.6, -0.5
    sim = Simulator(cm, relinearize=False)
    traj = sim.rollout(x0, lqr(cm), cm.horizon)
    m = Model(which, problem_class="contact")
    hz = add_horizon(m, sim.lcs, x0, cm.horizon, contact_model=cm)
    std = m.compile()
    x = to_vector(hz.assignment(traj), std.n)
    res = std.residuals(x)
    assert max(res.values()) < 1e-8
    assert traj.z.any() and not traj.z.all()
    # the rows do constrain: flipping the modes of the active pairs breaks them
    assign = hz.assignment(traj)
    assign[hz.z] = 1.0 - assign[hz.z]
    assert std.residuals(to_vector(assign, std.n))["rows"] > 1e-3


def test_horizon_sizes_and_bounds(hm):
    m = Model("h", problem_class="contact")
    hz = add_horizon(m, hm.lcs(hm.x_star), hm.x_star, 10, contact_model=hm)
    std = m.compile()
    assert int(std.integer.sum()) == 380
    assert hz.x.shape == (11, 22) and hz.u.shape == (10, 11) and hz.z.shape == (10, 38)
    assert np.isfinite(std.lb).all() and np.isfinite(std.ub).all()
    np.testing.assert_array_equal(std.lb[hz.x.idx[0]], hm.x_star)
    np.testing.assert_array_equal(std.ub[hz.x.idx[0]], hm.x_star)
    # position bounds shrink to what the velocity bound can reach from x0
    q1 = hz.x.idx[1, :11]
    assert np.all(std.ub[q1] - std.lb[q1] <= 2 * hm.dt * hm.v_max + 1e-12)


def test_warm_start_outside_the_bounds_is_named(cp):
    x0 = np.array([0.0, 0.0, 19.0, 0.0])
    sim = Simulator(cp, relinearize=False)
    traj = sim.rollout(x0, lambda x: np.array([20.0]), cp.horizon)
    m = Model("h")
    hz = add_horizon(m, sim.lcs, x0, cp.horizon, contact_model=cp)
    with pytest.raises(StateBoundsError, match="h.x"):
        hz.assignment(traj)
    assert hz.binary_assignment(traj)[hz.z].shape == (cp.horizon, 8)


def test_simulator_rejects_bad_input(cp):
    sim = Simulator(cp, dt=0.01)
    with pytest.raises(InvalidStateError):
        sim.step([0, 0, np.nan, 0], [0.0])
    with pytest.raises(InvalidStateError):
        sim.step([0, 0, 0, 0], [np.nan])
    with pytest.raises(InputLimitError):
        sim.step([0, 0, 0, 0], [20.5])
    with pytest.raises(PenetrationError):
        sim.step([1.3, 0.4, 0, 0], [0.0])
    with pytest.raises(PenetrationError):
        Simulator(cp, dt=0.01, relinearize=False).rollout([1.3, 0.4, 0, 0], None, 2)
