"""Bases, derivative maps, SOS identities and the exact face maxima, checked by quadrature,
finite differences and dense sampling."""
import numpy as np
import pytest

from contactmip.uav.basis import Basis, derivative_gram, power_eval
from contactmip.uav.errors import UAVError
from contactmip.uav.sos import sos_structure, triangle_pairs
from contactmip.uav.trajectory import PiecewisePolynomial, face_maxima

NODES, WEIGHTS = np.polynomial.legendre.leggauss(20)
T_Q, W_Q = (NODES + 1) / 2, WEIGHTS / 2          # Gauss-Legendre on [0, 1]


def test_shifted_legendre_is_orthogonal_on_unit_interval():
    b = Basis("legendre", 6)
    Phi = np.vander(T_Q, 7, increasing=True) @ b.T.T          # (nodes, k)
    G = Phi.T @ (W_Q[:, None] * Phi)
    assert np.allclose(G, np.diag(1.0 / (2 * np.arange(7) + 1)), atol=1e-12)
    assert np.allclose(b.T.sum(axis=1), 1.0)                   # P_k(1) = 1


@pytest.mark.parametrize("kind", ["legendre", "monomial"])
def test_power_conversion_round_trip(kind):
    b = Basis(kind, 5)
    C = np.random.default_rng(1).normal(size=(3, 6, 2))
    assert np.allclose(b.from_power(b.to_power(C)), C)


@pytest.mark.parametrize("order", [1, 3, 4])
def test_derivative_gram_matches_quadrature(order):
    p = np.random.default_rng(order).normal(size=6)
    dp = np.polynomial.polynomial.polyder(p, order)
    exact = W_Q @ np.polynomial.polynomial.polyval(T_Q, dp) ** 2
    assert p @ derivative_gram(5, order) @ p == pytest.approx(exact, rel=1e-10)


@pytest.mark.parametrize("kind,degree", [("legendre", 1), ("legendre", 3), ("monomial", 5)])
def test_cost_squares_equal_the_cost_by_quadrature(kind, degree):
    """The cost as weighted squares (what the mixed-integer models take) equals
    weight * sum_j int_0^1 ||P_j^(order)||^2 by quadrature of the pieces' power form."""
    from contactmip.uav.space import TrajectorySpace
    space = TrajectorySpace(Basis(kind, degree), 3, 2, 0.5)
    x = np.random.default_rng(degree).normal(size=(4, space.nvar))
    for order in range(1, min(degree, 4) + 1):
        F, w = space.cost_squares(order, 0.01)
        for xi in x:
            p = space.trajectory(xi).power                        # (pieces, d+1, n)
            dp = np.polynomial.polynomial.polyder(p, order, axis=1)
            vals = np.einsum("kin,iq->kqn", dp, T_Q[None, :] ** np.arange(dp.shape[1])[:, None])
            exact = 0.01 * np.einsum("q,kqn->", W_Q, vals ** 2)
            assert w @ (F @ xi) ** 2 == pytest.approx(exact, rel=1e-9, abs=1e-12)


def test_physical_derivatives_by_finite_differences():
    rng = np.random.default_rng(2)
    traj = PiecewisePolynomial(Basis("legendre", 5), rng.normal(size=(3, 6, 2)), [0.5, 0.8, 1.1])
    tau, h = np.array([0.2, 0.9, 1.7]), 1e-6
    for k in range(3):
        fd = (traj(tau + h, k) - traj(tau - h, k)) / (2 * h)
        assert np.allclose(fd, traj(tau, k + 1), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5, 6])
def test_sos_identity_reproduces_t_s1_plus_1mt_s2(degree):
    """q = L @ gram entries equals t s1 + (1-t) s2 (odd) or s1 + t(1-t) s2 (even), eq. 3.10."""
    st = sos_structure(degree)
    rng = np.random.default_rng(degree)
    entries, polys = [], []
    for s in st.sizes:
        F = rng.normal(size=(s, s))
        Q = F @ F.T
        entries += [Q[i, j] for i, j in triangle_pairs(s)]
        z = np.vander(T_Q, s, increasing=True)
        polys.append(np.einsum("ti,ij,tj->t", z, Q, z))
    t = T_Q
    w = (t, 1 - t) if degree % 2 else (np.ones_like(t), t * (1 - t))
    direct = w[0] * polys[0] + w[1] * polys[1]
    q = st.L @ np.array(entries)
    assert np.allclose(np.polynomial.polynomial.polyval(t, q), direct, atol=1e-10)


def test_face_maxima_are_exact_against_dense_sampling():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(5, 2))
    A /= np.linalg.norm(A, axis=1)[:, None]
    b = rng.normal(size=5)
    for k in range(60):
        # degrees 1-5 (closed-form roots up to 3, numpy's root finder above), with vanishing
        # and tiny leading coefficients
        p = rng.normal(size=(1 + k % 5 + 1, 2)) * 3
        if k % 3 == 1:
            p[-1] = 0.0
        elif k % 3 == 2:
            p[-1] *= 1e-12
        exact = face_maxima(p, A, b)
        t = np.linspace(0, 1, 20001)
        sampled = (power_eval(p, t) @ A.T - b).max(axis=0)
        assert np.all(exact >= sampled - 1e-12)
        assert np.allclose(exact, sampled, atol=1e-6)


@pytest.mark.parametrize("degree", [1, 3, 5])
def test_face_extrema_of_stacked_pieces_equal_one_piece_at_a_time(degree):
    from contactmip.uav.trajectory import face_extrema
    rng = np.random.default_rng(degree)
    A = rng.normal(size=(4, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    b = rng.normal(size=4)
    P = rng.normal(size=(5, degree + 1, 3))
    worst, where = face_extrema(P, A, b)
    assert worst.shape == where.shape == (5, 4)
    for k in range(5):
        w, t = face_extrema(P[k], A, b)
        assert np.array_equal(w, worst[k]) and np.array_equal(t, where[k])


def test_bad_basis_and_degree_are_named():
    with pytest.raises(UAVError, match="basis"):
        Basis("chebyshev", 3)
    with pytest.raises(UAVError, match="degree"):
        Basis("legendre", 0)


def test_implied_coefficient_bounds_hold_for_pieces_inside_the_box():
    """Random cubics scaled into the regions' bounding box keep their Legendre coefficients
    within formulation.coefficient_bounds (so adding those bounds removes no plan)."""
    from contactmip.geometry import Polytope
    from contactmip.uav.formulation import coefficient_bounds
    from contactmip.uav.space import TrajectorySpace
    box = Polytope.from_box([-1.0, 2.0], [3.0, 4.0])
    space = TrajectorySpace(Basis("legendre", 3), 1, 2, 0.5)
    lo, hi = coefficient_bounds(space, [box], 100.0)
    rng = np.random.default_rng(5)
    centre, half = np.array([1.0, 3.0]), np.array([2.0, 1.0])
    hits = 0
    for _ in range(200):
        p = rng.normal(size=(4, 2))
        p[0] = 0.0
        vals = power_eval(p, np.linspace(0, 1, 2001))
        scale = np.abs(vals - vals.mean(axis=0)).max(axis=0) + 1e-12
        p = p / scale * half
        p[0] = centre - power_eval(p, np.linspace(0, 1, 2001)).mean(axis=0)
        C = Basis("legendre", 3).from_power(p).reshape(-1)
        ok_box = np.all(np.abs(power_eval(p, np.linspace(0, 1, 2001)) - centre) <= half + 1e-9)
        if ok_box:
            hits += 1
            assert np.all(C >= lo - 1e-9) and np.all(C <= hi + 1e-9)
    assert hits > 50
    assert np.all(hi - lo < 200.0)                    # tighter than the +-100 default
