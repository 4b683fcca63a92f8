"""Maximum-volume inscribed ellipsoid against closed forms, each answer's certificate verified
(`verify`, from the fuzz: exact containment, the dual bound recomputed).

For a simplex with vertices v_0..v_n and centroid c the answer is centred at c with shape
E = sum (v_i - c)(v_i - c)^T / (n (n + 1)) (the image of a regular simplex's insphere; for a
triangle this is the Steiner inellipse)."""
import numpy as np
import pytest

from contactmip.geometry import (Ellipsoid, EllipsoidOptions, GeometryError, NonFiniteInputError,
                                 Polytope, SolverError, UnboundedPolytopeError,
                                 inscribed_ellipsoid)
from test_geometry_ellipsoid_fuzz import verify


def simplex_ellipsoid(V):
    n = V.shape[1]
    c = V.mean(axis=0)
    D = V - c
    return c, D.T @ D / (n * (n + 1))


def assert_same(E, centre, shape, rtol=1e-5):
    scale = np.abs(shape).max()
    assert np.allclose(E.d, centre, atol=rtol * np.sqrt(scale))
    assert np.allclose(E.C @ E.C, shape, atol=rtol * scale)


def test_unit_square():
    P = Polytope.from_box([0, 0], [1, 1])
    E = inscribed_ellipsoid(P)
    assert np.allclose(E.C, 0.5 * np.eye(2), atol=1e-7) and np.allclose(E.d, 0.5, atol=1e-7)
    assert verify(P, E) <= 1e-8


def test_random_triangles_give_the_steiner_inellipse():
    rng = np.random.default_rng(0)
    for _ in range(10):
        V = rng.normal(size=(3, 2)) * rng.uniform(0.1, 10)
        P = Polytope.from_vertices(V)
        E = inscribed_ellipsoid(P)
        c, S = simplex_ellipsoid(V)
        assert_same(E, c, S)
        verify(P, E)
        # Steiner: area ratio pi / (3 sqrt 3) of the triangle
        area = 0.5 * abs(np.linalg.det(V[1:] - V[0]))
        assert np.isclose(E.volume, np.pi / (3 * np.sqrt(3)) * area, rtol=1e-6)


def test_iris_distro_test_vectors_are_not_optimal():
    """iris-distro's MOSEK tests expect, for the triangle (0,0), (1,0), (0,1) and the simplex
    x >= 0, sum x <= 1, ellipsoids that fit (to their printed digits) but are 3.0 % and 7.7 %
    smaller than the closed form, which our certified answers reach."""
    cases = [(np.array([[0, 0], [1, 0], [0, 1]], float),
              [[0.332799, -0.132021], [-0.132021, 0.332799]], [0.358029, 0.358029]),
             (np.vstack([np.zeros(3), np.eye(3)]),
              [[0.2523, -0.0740, -0.0740], [-0.0740, 0.2523, -0.0740],
               [-0.0740, -0.0740, 0.2523]], [0.2732] * 3)]
    for (V, C, d), loss in zip(cases, [0.030, 0.077]):
        P = Polytope.from_vertices(V)
        theirs = Ellipsoid(C, d)
        assert theirs.inside(P, 2e-4)
        E = inscribed_ellipsoid(P)
        assert_same(E, *simplex_ellipsoid(V))
        assert verify(P, E) <= 1e-8
        assert np.isclose(1 - theirs.volume / E.volume, loss, atol=1e-3)


def test_regular_tetrahedron_insphere():
    V = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    E = inscribed_ellipsoid(Polytope.from_vertices(V))
    R = np.sqrt(3.0)                                   # circumradius; inradius is R / 3
    assert np.allclose(E.C, R / 3 * np.eye(3), atol=1e-6) and np.allclose(E.d, 0, atol=1e-6)


def test_random_simplex_in_four_dimensions():
    V = np.random.default_rng(1).normal(size=(5, 4))
    E = inscribed_ellipsoid(Polytope.from_vertices(V))
    assert_same(E, *simplex_ellipsoid(V))


def test_box_in_3d():
    E = inscribed_ellipsoid(Polytope.from_box([-1, 2, 0], [3, 3, 10]))
    assert np.allclose(E.C, np.diag([2, 0.5, 5]), atol=1e-6)
    assert np.allclose(E.d, [1, 2.5, 5], atol=1e-6)


@pytest.mark.parametrize("lower,upper", [
    ([0, 0], [1e-6, 1e-6]),            # tiny
    ([0, 0], [1, 1e-6]),               # thin
    ([5e3, 0, 0], [5e3 + 1, 1e-5, 1e3]),  # thin, large and off-centre
])
def test_tiny_and_thin_boxes_are_exact(lower, upper):
    lo, hi = np.array(lower, float), np.array(upper, float)
    P = Polytope.from_box(lo, hi)
    E = inscribed_ellipsoid(P)
    verify(P, E)
    assert np.allclose(np.diag(E.C), (hi - lo) / 2, rtol=1e-5)
    assert np.allclose(E.d, (hi + lo) / 2, rtol=1e-9, atol=1e-6 * (hi - lo).min())


def test_answer_lies_inside_and_is_maximal_against_perturbations():
    rng = np.random.default_rng(2)
    P = Polytope(rng.normal(size=(12, 3)), np.ones(12))
    E = inscribed_ellipsoid(P)
    assert E.inside(P)
    verify(P, E)
    # no feasible enlargement: scaling up by 1e-4 leaves the polytope
    assert not Ellipsoid(E.C * (1 + 1e-4), E.d).inside(P)


def test_warm_start_from_a_frame_gives_the_same_answer_and_never_less():
    rng = np.random.default_rng(3)
    P = Polytope(rng.normal(size=(10, 3)), np.ones(10))
    E = inscribed_ellipsoid(P)
    for frame in (Ellipsoid(0.5 * E.C, E.d), Ellipsoid(np.diag([1e-3, 1e-3, 1e-3]), E.d), E):
        F = inscribed_ellipsoid(P, frame=frame)
        verify(P, F, frame)
        assert F.certificate.method == "warm start"
        assert np.isclose(F.volume, E.volume, rtol=1e-8)
    outside = Ellipsoid(np.eye(3), E.d + 100)          # not inside: the Chebyshev ball is used
    F = inscribed_ellipsoid(P, frame=outside)
    assert F.certificate.method == "Chebyshev ball" and np.isclose(F.volume, E.volume, rtol=1e-8)


def test_a_certificate_cannot_pass_a_wrong_answer():
    """The dual bound is tight: a shrunken or off-centre copy of the answer gets a gap at least
    its loss of log volume."""
    from contactmip.geometry.ellipsoid import certify
    P = Polytope.from_vertices(np.array([[0, 0], [3, 0], [0, 1]], float))
    E = inscribed_ellipsoid(P)
    cert = E.certificate
    small = certify(P, 0.99 * E.C, E.d, cert.lam, cert.W, "test")
    assert small.margin > 0 and small.gap >= 2 * -np.log(0.99) - 1e-8
    moved = certify(P, 0.9 * E.C, E.d + [0.01, 0.0], cert.lam, cert.W, "test")
    assert moved.gap > 2 * -np.log(0.9)
    big = certify(P, 1.01 * E.C, E.d, cert.lam, cert.W, "test")
    assert big.margin < 0


def test_ellipsoid_type_checks():
    E = Ellipsoid(np.diag([2.0, 1.0]), [0, 0])
    assert np.isclose(E.volume, 2 * np.pi)
    assert E.contains([1.9, 0]) and not E.contains([0, 1.1])
    with pytest.raises(NonFiniteInputError):
        Ellipsoid(np.eye(2), [np.nan, 0])
    with pytest.raises(UnboundedPolytopeError):
        inscribed_ellipsoid(Polytope(np.array([[0, 1.0], [0, -1]]), np.array([1.0, 1])))
    half_strip = Polytope(np.array([[0, 1.0], [0, -1], [-1, 0]]), np.array([1.0, 0, 0]))
    for frame in (None, Ellipsoid.ball([1.0, 0.5], 0.5)):   # its Chebyshev ball is finite
        with pytest.raises(UnboundedPolytopeError):
            inscribed_ellipsoid(half_strip, frame=frame)
    with pytest.raises(GeometryError):
        EllipsoidOptions(tolerance=0.0)
    with pytest.raises(GeometryError):
        EllipsoidOptions(tolerance=1e-3, max_gap=1e-6)


def test_an_unreachable_gap_is_a_solver_error_naming_what_was_tried():
    P = Polytope.from_box([0, 0], [1, 1])
    with pytest.raises(SolverError, match="Chebyshev ball"):
        inscribed_ellipsoid(P, EllipsoidOptions(tolerance=1e-300, max_gap=1e-300))


# The polytope and frame IRIS handed the ellipsoid step in `scenes.forest().grow_regions()`,
# where Clarabel 0.11 stopped after 4 iterations (InsufficientProgress) at any tolerance.
FOREST_AB = np.array([
    [1.0, 0.0, 0.0, 3.0],
    [0.0, 1.0, 0.0, 13.0],
    [0.0, 0.0, 1.0, 2.0],
    [-1.0, -0.0, -0.0, 3.0],
    [-0.0, -1.0, -0.0, 2.0],
    [-0.0, -0.0, -1.0, -0.01],
    [0.99764807650583887, 0.068544259017075879, -1.9973689480598988e-16, 1.1705345144860431],
    [0.41856196381344185, 0.90818824174762092, 1.3280805490560156e-16, 4.4540667963149287],
    [-0.23172496374933718, -0.9727813429416543, 1.3522157943419193e-18, -2.0149642988067193]])
FOREST_FRAME = Ellipsoid(
    [[1.8934893425703356, -0.3824123451702558, -1.2636785933893712e-18],
     [-0.3824123451702558, 1.5046456584140873, 1.6841200784703676e-18],
     [-1.2636785933893712e-18, 1.6841200784703676e-18, 0.99499999999647482]],
    [-1.068280275940132, 3.8783233344543193, 1.004999999996475])


def test_the_forest_polytope_and_its_perturbations():
    P = Polytope(FOREST_AB[:, :3], FOREST_AB[:, 3])
    E = inscribed_ellipsoid(P, frame=FOREST_FRAME)
    verify(P, E, FOREST_FRAME)
    assert np.isclose(inscribed_ellipsoid(P).volume, E.volume, rtol=1e-8)
    rng = np.random.default_rng(4)
    for size in 10.0 ** rng.uniform(-12, -6, 60):
        Q = Polytope(P.A + size * rng.normal(size=P.A.shape), P.b + size * rng.normal(size=9))
        for frame in (FOREST_FRAME, None):
            F = inscribed_ellipsoid(Q, frame=frame)
            verify(Q, F, frame)
            assert abs(np.log(F.volume / E.volume)) < 1e-4
