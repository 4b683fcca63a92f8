"""Models from URDF through Pinocchio, checked against hand derivations and finite differences."""
import numpy as np
import pytest

from contactmip.contact import (HumanoidConfig, InputLimitError, InvalidStateError,
                                PenetrationError, StateBoundsError, cartpole, humanoid)
from contactmip.contact.lqr import linearize_continuous

MC, MP, LC, IP, G = 0.1, 1.0, 0.5, 0.0835, 9.81  # LearningMPC.jl's cart-pole


def cartpole_by_hand(x, u):
    """Lagrange's equations of the cart-pole, derived on paper: H(q) qdd + n(q, v) = B u."""
    _, th, _, thd = x
    H = np.array([[MC + MP, MP * LC * np.cos(th)], [MP * LC * np.cos(th), MP * LC**2 + IP]])
    n = np.array([-MP * LC * np.sin(th) * thd**2, -MP * G * LC * np.sin(th)])
    return H, n, np.concatenate([x[2:], np.linalg.solve(H, np.array([u[0], 0.0]) - n)])


def test_cartpole_pinocchio_matches_hand_derived_model():
    cm = cartpole()
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = rng.normal(size=4) * [1, 1, 2, 2]
        H, n, _ = cartpole_by_hand(x, [0.0])
        np.testing.assert_allclose(cm.robot.mass_matrix(x[:2]), H, atol=1e-12)
        np.testing.assert_allclose(cm.robot.bias(x[:2], x[2:]), n, atol=1e-12)
    tip = cm.robot.point_positions([0.3, 0.4], ["pole_tip"])[0]
    np.testing.assert_allclose(tip, [0.3 + np.sin(0.4), np.cos(0.4)], atol=1e-12)


def test_cartpole_linearisation_matches_finite_differences_of_nonlinear_model():
    cm = cartpole()
    rng = np.random.default_rng(1)
    eps = 1e-6
    for x in [np.zeros(4)] + [rng.normal(size=4) for _ in range(5)]:
        u = rng.normal(size=1)
        A, B, f = linearize_continuous(cm, x, u)
        f_fd = lambda xx, uu: cartpole_by_hand(xx, uu)[2]  # noqa: E731
        A_fd = np.array([(f_fd(x + eps * e, u) - f_fd(x - eps * e, u)) / (2 * eps) for e in np.eye(4)]).T
        B_fd = ((f_fd(x, u + eps) - f_fd(x, u - eps)) / (2 * eps))[:, None]
        np.testing.assert_allclose(A, A_fd, atol=1e-6)
        np.testing.assert_allclose(B, B_fd, atol=1e-6)
        np.testing.assert_allclose(f, f_fd(x, u), atol=1e-12)


def test_lcs_free_dynamics_is_the_euler_step_of_the_linearisation_about_upright():
    """The LCS's force-free step from upright equals x + h (A x + B u) with A, B from finite
    differences of the hand-derived model (explicit bias, semi-implicit positions)."""
    cm = cartpole()
    h = 0.025
    lcs = cm.lcs(np.zeros(4), h)
    eps = 1e-6
    f = lambda xx, uu: cartpole_by_hand(xx, uu)[2]  # noqa: E731
    A = np.array([(f(eps * e, [0.0]) - f(-eps * e, [0.0])) / (2 * eps) for e in np.eye(4)]).T
    B = (f(np.zeros(4), [eps]) - f(np.zeros(4), [-eps]))[:, None] / (2 * eps)
    x, u = np.array([0.1, 0.05, -0.2, 0.3]), np.array([2.0])
    xn = lcs.free_state(x, u)
    v_next = x[2:] + h * (A @ x + B @ u)[2:]
    np.testing.assert_allclose(xn[2:], v_next, atol=1e-7)
    np.testing.assert_allclose(xn[:2], x[:2] + h * v_next, atol=1e-7)


def test_humanoid_dimensions_parameters_and_nominal_posture():
    hm = humanoid()
    assert (hm.nx, hm.nu) == (22, 11)
    assert hm.robot.total_mass == pytest.approx(1.5)
    lcs = hm.lcs(hm.x_star)
    assert lcs.nf == 38  # binaries per step of the original: 4 contacts x 4 + 11 joints x 2
    assert humanoid(HumanoidConfig(contacts="all")).lcs(hm.x_star).nf == 8 * 4 + 22
    assert humanoid(HumanoidConfig(base_limits=False)).lcs(hm.x_star).nf == 16 + 16
    gaps = dict(zip([c.name for c in hm.contacts], hm.gaps(hm.x_star)))
    assert gaps["l_foot-floor"] == pytest.approx(0, abs=1e-12)
    assert gaps["r_foot-floor"] == pytest.approx(0, abs=1e-12)
    assert gaps["l_hand-wall"] > 0.3 and gaps["l_foot-wall"] == pytest.approx(0.89)
    # base inputs exist but cannot act
    assert np.all(hm.u_hi[:3] == 0) and np.all(hm.u_lo[:3] == 0)


def test_humanoid_gravity_and_jacobians_against_finite_differences():
    hm = humanoid()
    r = hm.robot
    rng = np.random.default_rng(4)
    q = hm.x_star[:11] + 0.05 * rng.normal(size=11)
    eps = 1e-6
    V = lambda qq: r.energy(qq, np.zeros(11))  # noqa: E731
    grad = np.array([(V(q + eps * e) - V(q - eps * e)) / (2 * eps) for e in np.eye(11)])
    np.testing.assert_allclose(r.bias(q, np.zeros(11)), grad, atol=1e-6)
    names = list(r.points)
    J = r.point_jacobians(q, names)
    J_fd = np.stack([(r.point_positions(q + eps * e, names) - r.point_positions(q - eps * e, names))
                     / (2 * eps) for e in np.eye(11)], axis=-1)
    np.testing.assert_allclose(J, J_fd, atol=1e-6)
    # standing: the floor carries the weight through the base's vertical coordinate
    assert r.bias(hm.x_star[:11], np.zeros(11))[1] == pytest.approx(1.5 * 9.81)


def test_bad_states_and_inputs_are_typed_errors():
    cm, hm = cartpole(), humanoid()
    with pytest.raises(InvalidStateError):
        cm.check_state([0, np.nan, 0, 0])
    with pytest.raises(InvalidStateError):
        cm.check_state([0, 0, 0])
    with pytest.raises(InputLimitError, match="cart force"):
        cm.check_input([25.0])
    with pytest.raises(PenetrationError, match="right_wall"):
        cm.check_penetration([1.2, 0.5, 0, 0])  # tip at x = 1.68, wall at 1.5
    x = hm.x_star.copy()
    x[hm.robot.joint_index("l_leg_extension")] = 1.0  # limit 0.95
    with pytest.raises(StateBoundsError, match="l_leg_extension"):
        hm.check_state(x)


def test_implicit_bias_variant_agrees_to_second_order():
    """LCPSim.jl's variant (bias linearised in the next state) differs from eq. 5.1a's explicit
    bias by O(h^2) in the next state; each satisfies its own dynamics rows."""
    from contactmip.contact.lcs import linearize

    cm = cartpole()
    x_lin = np.array([0.2, 0.3, 1.0, -0.5])
    x, u = x_lin + 0.01, np.array([3.0])
    diffs = []
    for h in (0.02, 0.01, 0.005):
        ex, im = linearize(cm, x_lin, h, "explicit"), linearize(cm, x_lin, h, "implicit")
        xe, xi = ex.free_state(x, u), im.free_state(x, u)
        for L, xn in ((ex, xe), (im, xi)):
            assert np.abs(L.dynamics_residual(x, u, xn, np.zeros(L.nf))).max() < 1e-12
        diffs.append(np.abs(xe - xi).max())
    assert diffs[0] / diffs[1] == pytest.approx(4, rel=0.2)
    assert diffs[1] / diffs[2] == pytest.approx(4, rel=0.2)
