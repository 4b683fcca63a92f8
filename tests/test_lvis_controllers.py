"""The one-step controller (thesis 5.3.4): its mode enumeration equals the one-step MIQP solved by
branch and bound, on states free of and in contact with the walls."""
import numpy as np
import pytest

from contactmip.contact import add_horizon, cartpole, lqr
from contactmip.lvis.controllers import OneStep, lvis_controller, mpc_lqr_controller
from contactmip.lvis.evaluate import episode
from contactmip.lvis.nets import MLP
from contactmip.mip import Model, solve

STATES = [[1.0, 0.45, 2.0, 1.0], [-1.2, -0.3, -3.0, -1.0], [1.3, 0.15, 0.5, 3.0],
          [0.0, 0.0, 4.0, 2.0], [1.0, 0.5, 0.5, -0.2], [0.9, 0.6, 0.0, 0.0]]


@pytest.fixture(scope="module")
def cp():
    cm = cartpole()
    return cm, lqr(cm)


def one_step_miqp(cm, x, Wq, g, R):
    m = Model("one-step", problem_class="contact")
    hz = add_horizon(m, cm.lcs(x), x, 1, contact_model=cm)
    m.add_cost_quadform(hz.x[1] - cm.x_star, Wq)
    m.add_cost_squares(hz.u - cm.u_star, np.array([R]))
    m.add_cost_linear(g @ (hz.x[1] - cm.x_star))
    return solve(m, "scip", gap=1e-9), hz


def test_affine_step_is_the_lcs_at_the_state(cp):
    cm, _ = cp
    st = OneStep(cm)
    x = np.array([0.3, 0.2, 1.0, -2.0])
    lcs = cm.lcs(x)
    a, b, Pn, Pt, phi0, Jn, Jt = st.affine_step(x)
    for u in (-5.0, 3.0):
        assert np.allclose(lcs.free_state(x, np.array([u]))[2:], a + b * u)
    P = lcs.P[2:]
    s = lcs.slices
    assert np.allclose(P[:, s["cn"]], Pn)
    assert np.allclose(P[:, s["beta"]][:, 0::2], Pt)


@pytest.mark.parametrize("x", STATES)
def test_enumeration_matches_the_miqp(cp, x):
    cm, L = cp
    x = np.array(x)
    st = OneStep(cm)
    g = np.random.default_rng(int(1000 * abs(x).sum())).normal(size=4) * 100
    for Wq, gg in ((cm.Q + L.S, np.zeros(4)), (cm.Q, g)):
        sol = st.solve(x, Wq, gg, 0.1)
        res, hz = one_step_miqp(cm, x, Wq, gg, 0.1)
        assert res.status == "optimal"
        assert np.isclose(sol.cost, res.objective, rtol=1e-6, atol=1e-5)
        w = res.value(hz.w)[0]
        # same forces: the mode is the MIQP's (normal forces agree)
        assert np.allclose(sol.cn, w[:2], atol=1e-4 * max(1, w[:2].max()))


def test_contact_states_use_the_wall(cp):
    cm, L = cp
    sol = OneStep(cm).solve(np.array([1.3, 0.15, 0.5, 3.0]), cm.Q + L.S, np.zeros(4), 0.1)
    assert sol.cn[1] > 0 and sol.mode[1] != 0  # pressed into the right wall


def test_mpc_lqr_stabilises_a_small_push_and_lvis_runs(cp):
    cm, L = cp
    cost, x, ticks, failed, _ = episode(cm, mpc_lqr_controller(cm, L), [0, 0, 0.5, 0.3], 2.0)
    assert not failed and ticks == 200 and abs(x[1]) < 0.05 and cost < 100
    net = MLP(4).numpy()
    ctrl = lvis_controller(cm, net)
    _, _, ticks, failed, _ = episode(cm, ctrl, [0, 0, 0.5, 0.3], 0.2)
    assert ticks == 20 and len(ctrl.latency) == 20


def test_full_miqp_controller_matches_lqr_near_upright(cp):
    from contactmip.lvis.controllers import MIQPController
    cm, L = cp
    ctrl = MIQPController(cm, L, time_limit=2.0, gap=1e-4)
    x = np.array([0.02, -0.01, 0.05, 0.02])  # far from the walls: the LQR is nearly optimal
    u = ctrl(x)  # (it differs by the LCS's Euler step and the linearisation at x vs upright)
    assert np.allclose(u, L(x), rtol=0.05)
    assert len(ctrl.latency) == 1


def test_a_state_just_past_a_joint_limit_is_read_at_the_limit():
    """A soft-limit plant (MuJoCo) leaves a leg joint a few mm past its limit: the one-step
    controller reads it at the limit (the same input as at the clamped state), and a state
    further out than ``limit_slack`` is still refused by the model's state check."""
    from contactmip.contact import HumanoidConfig, StateBoundsError, humanoid

    hm = humanoid(HumanoidConfig())
    L = lqr(hm)
    k = hm.robot.joint_index("r_leg_extension")
    x = hm.x_star.copy()
    x[k] = hm.q_hi[k] + 0.0036
    clamped = hm.clamp_to_limits(x, 0.01)
    assert clamped[k] == hm.q_hi[k] and np.array_equal(np.delete(clamped, k), np.delete(x, k))
    assert np.array_equal(hm.clamp_to_limits(hm.x_star, 0.01), hm.x_star)
    u = mpc_lqr_controller(hm, L, time_limit=5)(x)
    u_at_limit = mpc_lqr_controller(hm, L, time_limit=5)(clamped)
    assert np.allclose(u, u_at_limit, atol=1e-6)
    far = x.copy()
    far[k] = hm.q_hi[k] + 0.05
    with pytest.raises(StateBoundsError):
        mpc_lqr_controller(hm, L, time_limit=5)(far)
