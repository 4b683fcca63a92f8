"""Polytope value type: H-form, vertices, Chebyshev ball, volume, containment, typed errors."""
import numpy as np
import pytest

from contactmip.geometry import (DegeneratePolytopeError, DimensionMismatchError,
                                 EmptyPolytopeError, NonFiniteInputError, Polytope,
                                 UnboundedPolytopeError)


def test_rows_are_unit_normalised_and_box_geometry():
    P = Polytope(np.array([[2.0, 0], [0, 3], [-1, 0], [0, -1]]), np.array([4.0, 3, 0, 0]))
    assert np.allclose(np.linalg.norm(P.A, axis=1), 1)
    assert np.isclose(P.volume, 2.0)                        # [0, 2] x [0, 1]
    c, r = P.chebyshev_ball
    assert np.isclose(r, 0.5) and np.isclose(c[1], 0.5) and 0.5 <= c[0] <= 1.5
    assert sorted(map(tuple, np.round(P.vertices, 9))) == [(0, 0), (0, 1), (2, 0), (2, 1)]


def test_from_vertices_hull_and_containment():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(40, 3))
    P = Polytope.from_vertices(pts)
    assert np.all(P.contains(pts, tol=1e-9))
    assert not P.contains(pts.max(axis=0) + 1.0)
    # a smaller hull inside is contained; the converse is not
    inner = Polytope.from_vertices(0.5 * pts)
    assert P.contains_polytope(inner) and not inner.contains_polytope(P)


def test_violation_is_a_distance_lower_bound_outside():
    P = Polytope.from_box([0, 0], [1, 1])
    pts = np.array([[2.0, 0.5], [3.0, 4.0], [0.5, 0.5]])
    v = P.violation(pts)
    assert np.isclose(v[0], 1.0) and np.isclose(v[1], 3.0) and v[2] < 0
    true_dist = np.array([1.0, np.hypot(2, 3)])
    assert np.all(v[:2] <= true_dist + 1e-12)


def test_reduced_drops_redundant_rows():
    P = Polytope(np.vstack([np.eye(2), -np.eye(2), [[1, 1]], [[1, 0]]]),
                 np.array([1, 1, 0, 0, 5, 3.0]))
    R = P.reduced()
    assert R.n_faces == 4 and np.isclose(R.volume, P.volume)


def test_simplex_volume_in_five_dimensions():
    n = 5
    P = Polytope.from_vertices(np.vstack([np.zeros(n), np.eye(n)]))
    assert np.isclose(P.volume, 1 / 120)


@pytest.mark.parametrize("A,b,err", [
    ([[1.0, 0], [-1, 0]], [-1.0, 0], EmptyPolytopeError),        # x <= -1 and x >= 0
    ([[np.nan, 0]], [1.0], NonFiniteInputError),
    ([[1.0, 0]], [1.0, 2.0], DimensionMismatchError),
])
def test_bad_h_input(A, b, err):
    with pytest.raises(err):
        Polytope(A, b).chebyshev_ball


def test_unbounded_and_degenerate():
    with pytest.raises(UnboundedPolytopeError):
        Polytope(np.array([[1.0, 0], [-1, 0], [0, 1]]), np.array([1.0, 1, 1])).vertices
    with pytest.raises(DegeneratePolytopeError):
        Polytope.from_vertices([[0, 0], [1, 1], [2, 2]])       # collinear
    with pytest.raises(DegeneratePolytopeError):
        Polytope.from_box([0, 0], [1, 0])
    with pytest.raises(EmptyPolytopeError):
        Polytope(np.zeros((1, 2)), np.array([-1.0]))           # 0 <= -1
