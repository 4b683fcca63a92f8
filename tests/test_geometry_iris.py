"""IRIS behaviour restated as geometric facts, each checked independently of the algorithm:
intersections by an LP of our own (scipy's HiGHS), distances by SLSQP, volumes by qhull."""
import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from contactmip.geometry import (ContainmentError, DegeneratePolytopeError, EmptyPolytopeError,
                                 IrisOptions, NonFiniteInputError, ObstacleSet, Polytope,
                                 SeedInObstacleError, SeedOutOfBoundsError, certify_region,
                                 iris)
from contactmip.geometry.worlds import random_boxes


def penetration(region, V):
    """max t s.t. A x + t <= b with x in conv(V): > 0 iff some point of the obstacle's hull lies
    strictly inside the region (touching gives 0)."""
    k, n = V.shape
    # variables: lambda (k), t
    c = np.r_[np.zeros(k), -1.0]
    A_ub = np.hstack([region.A @ V.T, np.ones((region.n_faces, 1))])
    A_eq = np.r_[np.ones(k), 0.0][None]
    res = linprog(c, A_ub=A_ub, b_ub=region.b, A_eq=A_eq, b_eq=[1.0],
                  bounds=[(0, None)] * k + [(None, None)], method="highs")
    assert res.status == 0
    return -res.fun


def distance(region, V):
    k, n = V.shape
    x0 = np.r_[region.chebyshev_ball[0], np.full(k, 1 / k)]
    res = minimize(lambda z: np.sum((z[:n] - V.T @ z[n:]) ** 2), x0, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda z: region.b - region.A @ z[:n]},
                                {"type": "eq", "fun": lambda z: z[n:].sum() - 1}],
                   bounds=[(None, None)] * n + [(0, None)] * k, options={"ftol": 1e-14})
    return np.sqrt(max(res.fun, 0.0))


def assert_obstacle_free(region, obstacles, tol=1e-7):
    for i, V in enumerate(obstacles):
        assert penetration(region, np.asarray(V)) <= tol, f"region overlaps obstacle {i}"


def test_no_obstacles_gives_the_bounds():
    r = iris([], np.array([1.0, 2.0]), ([0, 0], [4, 3]))
    assert r.ok and r.region.contains_polytope(Polytope.from_box([0, 0], [4, 3]))
    assert np.isclose(r.region.volume, 12.0)
    assert np.allclose(r.ellipsoid.C, np.diag([2, 1.5]), atol=1e-6)


def test_ball_obstacle_in_a_box_gets_tangent_faces():
    K, rad = 64, 0.5
    ang = 2 * np.pi * np.arange(K) / K
    ball = rad * np.c_[np.cos(ang), np.sin(ang)]
    bounds = Polytope.from_box([-1, -1], [1, 1])
    r = iris([ball], np.array([0.8, 0.1]), bounds)
    faces = [i for i in range(r.region.n_faces)
             if not np.any(np.all(np.isclose(bounds.A, r.region.A[i]), axis=1))]
    assert faces, "some face must come from the obstacle"
    for i in faces:                            # distance from the centre = the radius
        d = -r.region.b[i]                      # a^T 0 - b with the ball on the far side
        assert rad * np.cos(np.pi / K) - 1e-9 <= d <= rad + 1e-9
    assert_obstacle_free(r.region, [ball])


def test_region_stretches_along_a_free_corridor():
    walls = [np.array([[0, 0], [10, 0], [10, 4], [0, 4]], float),
             np.array([[0, 6], [10, 6], [10, 10], [0, 10]], float),
             np.array([[-1, 3], [0.5, 3], [0.5, 7], [-1, 7]], float)]   # a block at the left end
    r = iris(walls, np.array([5.0, 5.0]), ([0, 0], [10, 10]))
    V = r.region.vertices
    assert np.isclose(r.region.volume, 9.5 * 2, rtol=1e-6)
    assert np.isclose(V[:, 0].max() - V[:, 0].min(), 9.5) and np.isclose(np.ptp(V[:, 1]), 2.0)
    assert_obstacle_free(r.region, walls)


def test_n_dimensional_box():
    n = 5
    lo, hi = -np.ones(n), np.ones(n)
    block = Polytope.from_box(np.r_[0.5, -np.ones(n - 1)], np.r_[2.0, np.ones(n - 1)])
    r = iris([block], np.zeros(n), (lo, hi))
    assert np.isclose(r.region.volume, 1.5 * 2 ** (n - 1), rtol=1e-6)
    assert np.allclose(np.diag(r.ellipsoid.C), np.r_[0.75, np.ones(n - 1)], atol=1e-5)
    assert np.allclose(r.ellipsoid.d, np.r_[-0.25, np.zeros(n - 1)], atol=1e-5)


@pytest.mark.parametrize("dim,count", [(2, 300), (3, 120)])
def test_random_worlds_regions_never_intersect(dim, count):
    rng = np.random.default_rng(dim)
    w = random_boxes(rng, count, dim)
    obs = w.obstacle_set()
    volumes_checked = 0
    for _ in range(3):
        seed = rng.uniform(w.lower, w.upper)
        if obs.colliding(seed).size:
            continue
        r = iris(obs, seed, w.bounds)
        assert r.ok and r.ellipsoid.inside(r.region)     # (IRIS may move off its seed)
        assert_obstacle_free(r.region, w.obstacles)
        vols = [h.volume for h in r.history]
        assert np.all(np.diff(vols) >= -1e-6 * vols[-1])   # E_k fits in P_{k+1}: monotone
        volumes_checked += 1
    assert volumes_checked


def test_margin_keeps_every_obstacle_at_distance():
    rng = np.random.default_rng(7)
    w = random_boxes(rng, 40, 2)
    obs = w.obstacle_set()
    seed = next(p for p in rng.uniform(0, 10, (50, 2)) if not obs.colliding(p, 0.3).size)
    r = iris(obs, seed, w.bounds, IrisOptions(margin=0.2))
    for V in w.obstacles:
        assert distance(r.region, V) >= 0.2 - 1e-5
    assert r.verify(obs, margin=0.2) and not np.all(certify_region(r.region, obs, margin=0.5))
    report = r.verify(obs, margin=0.5)        # names exactly the obstacles nearer than 0.5
    assert report["ellipsoid"].ok and report["ellipsoid"].value <= 1e-9
    near = [f"obstacle {i}" for i, V in enumerate(w.obstacles) if distance(r.region, V) < 0.5 - 1e-6]
    assert near and set(near) <= set(report.failures)
    assert all(distance(r.region, w.obstacles[int(n.split()[1])]) < 0.5 + 1e-6
               for n in report.failures)


def test_required_point_is_kept():
    rng = np.random.default_rng(0)
    w = random_boxes(rng, 8, 2)
    seed = rng.uniform(0, 10, 2)
    p = np.array([0.13509650502241122, 1.7031789658543235])   # in the first polytope only
    free = iris(w.obstacles, seed, w.bounds)
    assert not free.region.contains(p)
    kept = iris(w.obstacles, seed, w.bounds, IrisOptions(require_containment=[p]))
    assert kept.ok and kept.region.contains(p) and kept.verify(w.obstacles)
    with pytest.raises(ContainmentError):
        iris(w.obstacles, seed, w.bounds, IrisOptions(require_containment=[[9.99, 0.01], p]))


def test_certificate_falls_back_to_exact_distance():
    # a triangle region with a square near its apex: no face of the region separates them
    region = Polytope.from_vertices([[0, 0], [4, 0], [2, 2]])
    square = np.array([[3.2, 1.9], [3.6, 1.9], [3.6, 2.3], [3.2, 2.3]])
    assert certify_region(region, [square])[0]
    assert penetration(region, square) < 0
    inside = square - [1.2, 0.9]                     # now overlapping the triangle
    assert not certify_region(region, [inside])[0] and penetration(region, inside) > 0


def test_bad_seeds_are_reported():
    box = np.array([[4, 4], [6, 4], [6, 6], [4, 6]], float)
    with pytest.raises(SeedInObstacleError):
        iris([box], np.array([5.0, 5.0]), ([0, 0], [10, 10]))
    with pytest.raises(SeedOutOfBoundsError):
        iris([box], np.array([11.0, 5.0]), ([0, 0], [10, 10]))
    flagged = iris([box], np.array([4.0, 5.0]), ([0, 0], [10, 10]), IrisOptions(on_failure="flag"))
    assert flagged.status == "seed_in_obstacle" and flagged.region is None and not flagged.ok
    assert "obstacle" in flagged.message
    near = iris([box], np.array([3.9, 5.0]), ([0, 0], [10, 10]),
                IrisOptions(margin=0.2, on_failure="flag"))
    assert near.status == "seed_in_obstacle"


def test_bad_obstacles_and_nan_are_typed_errors():
    bounds = ([0, 0], [10, 10])
    with pytest.raises(DegeneratePolytopeError, match="obstacle 1"):
        iris([[[5, 5], [6, 5], [5, 6]], [[1, 1], [2, 2], [3, 3]]], np.array([8.0, 8.0]), bounds)
    with pytest.raises(EmptyPolytopeError, match="obstacle 0"):
        iris([np.empty((0, 2))], np.array([8.0, 8.0]), bounds)
    empty = Polytope(np.array([[1.0, 0], [-1, 0]]), np.array([1.0, -2.0]))
    with pytest.raises(EmptyPolytopeError, match="obstacle 0"):
        iris([empty], np.array([8.0, 8.0]), bounds)
    with pytest.raises(NonFiniteInputError):
        iris([], np.array([np.nan, 1.0]), bounds)
    with pytest.raises(NonFiniteInputError):
        ObstacleSet([[[0, 0], [1, np.nan], [0, 1]]])


def test_configuration_space_with_yaw():
    # (x, y, yaw) obstacle given in H-form
    ob = Polytope.from_box([1, -1, -0.5], [2, 1, 0.5])
    r = iris([ob], np.array([0.0, 0.0, 0.0]), ([-3, -3, -np.pi], [3, 3, np.pi]))
    assert r.ok and r.region.dim == 3
    assert_obstacle_free(r.region, [ob.vertices])
