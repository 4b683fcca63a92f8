"""Obstacle-face baseline (3.2.7) against enumeration and the region formulation, the degree-5
re-solve (3.2.5), differential flatness by finite differences, scenes and the CLI."""
import functools
import itertools
import json

import numpy as np
import pytest

from contactmip.geometry import Polytope
from contactmip.uav import (BoundaryConditions, PiecewisePolynomial, PlannerOptions,
                            StartOutsideRegionsError, flat_state, plan, plan_faces, smooth,
                            solve_fixed)
from contactmip.uav.basis import Basis
from contactmip.uav import scenes

WALL = [np.array([[4.0, 0.0], [6.0, 0.0], [6.0, 6.0], [4.0, 6.0]])]
LOWER, UPPER = np.zeros(2), np.full(2, 10.0)
BC = BoundaryConditions([1, 1], [9, 1])
# regions exactly covering the free space around the wall
REGIONS = [Polytope.from_box([0, 0], [4, 10]), Polytope.from_box([0, 6], [10, 10]),
           Polytope.from_box([6, 0], [10, 10])]


# (method, degree, pieces): cubics need 5 pieces to get round the wall from rest to rest
FACE_CASES = [(method, degree, pieces) for method in ("cuts", "sos")
              for degree, pieces in ((1, 3), (3, 5))]


@pytest.fixture(scope="module", params=FACE_CASES, ids=[f"{m}-deg{d}" for m, d, _ in FACE_CASES])
def faces_plan(request):
    method, degree, pieces = request.param
    opts = PlannerOptions(degree=degree, pieces=pieces, gap=1e-4, method=method)
    return opts, plan_faces(WALL, LOWER, UPPER, BC, opts)


@functools.lru_cache(maxsize=None)
def best_face_choice(degree: int, pieces: int) -> float:
    """The cheapest of every choice of one wall face per piece, each its own SOS program."""
    opts = PlannerOptions(degree=degree, pieces=pieces)
    space = opts.space(2)
    wall = Polytope.from_vertices(WALL[0])
    box = Polytope.from_box(LOWER, UPPER)
    best = np.inf
    for choice in itertools.product(range(wall.n_faces), repeat=pieces):
        cons = [(j, np.vstack([box.A, -wall.A[[f]]]), np.concatenate([box.b, -wall.b[[f]]]))
                for j, f in enumerate(choice)]
        sol = solve_fixed(space, BC, cons, opts.smoothness, opts.order)
        if sol.status == "optimal":
            best = min(best, sol.objective)
    return best


def test_faces_match_enumeration_of_face_choices(faces_plan):
    """Both methods (sampled-time cuts, the thesis' SOS MISOCP) against the enumeration."""
    opts, res = faces_plan
    assert res.status == "optimal" and res.verify().ok
    best = best_face_choice(opts.degree, opts.pieces)
    assert best * (1 - 1e-6) <= res.objective <= best * (1 + 1e-4)
    assert res.bound <= best * (1 + 1e-6)
    assert res.settings["method"] == opts.method


def test_faces_are_no_costlier_than_regions_inside_the_free_space(faces_plan):
    """Each region lies in the free space, so every region plan is a face plan too."""
    opts, res = faces_plan
    reg = plan(REGIONS, BC, PlannerOptions(degree=opts.degree, pieces=opts.pieces, gap=1e-4))
    assert reg.verify().ok
    assert res.objective <= reg.objective * (1 + 1e-4)


@pytest.mark.parametrize("method", ["cuts", "sos"])
def test_faces_without_obstacles_plan_as_the_domain_box_region(method):
    opts = PlannerOptions(degree=3, pieces=3, gap=1e-4, method=method)
    res = plan_faces([], LOWER, UPPER, BC, opts)
    box = plan([Polytope.from_box(LOWER, UPPER)], BC, PlannerOptions(degree=3, pieces=3, gap=1e-4))
    assert res.status == "optimal" and res.verify().ok
    assert res.objective == pytest.approx(box.objective, rel=1e-4)


def test_faces_reject_a_start_inside_an_obstacle():
    with pytest.raises(StartOutsideRegionsError, match="obstacle"):
        plan_faces(WALL, LOWER, UPPER, BoundaryConditions([5, 1], [9, 1]), PlannerOptions(degree=1))


def test_degree5_resolve_keeps_assignment_and_verifies():
    res = plan(REGIONS, BC, PlannerOptions(degree=3, pieces=6))
    snap = smooth(res)
    rep = snap.verify()
    assert rep.ok, rep
    assert snap.trajectory.degree == 5 and snap.continuity == 3
    assert np.array_equal(snap.assignment, res.assignment)
    assert snap.objective > 1e-3          # a C3 piecewise quintic cannot be a C2 cubic spline
    # with only C2 continuity the cubic solution itself is feasible and has zero snap
    c2 = smooth(res, continuity=2)
    assert c2.verify().ok
    assert c2.objective == pytest.approx(0.0, abs=1e-7)


def test_flatness_matches_finite_differences():
    rng = np.random.default_rng(4)
    traj = PiecewisePolynomial(Basis("legendre", 5), rng.normal(size=(1, 6, 3)), [2.0])
    yaw = PiecewisePolynomial(Basis("monomial", 3), 0.5 * rng.normal(size=(1, 4, 1)), [2.0])
    tau, h = np.linspace(0.2, 1.8, 7), 1e-5
    s, sp, sm = (flat_state(traj, tau + d, yaw) for d in (0.0, h, -h))
    W = np.einsum("tji,tjk->tik", s.rotation, (sp.rotation - sm.rotation) / (2 * h))
    assert np.allclose(W, -np.transpose(W, (0, 2, 1)), atol=1e-5)          # R' R_dot skew
    rates = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    assert np.allclose(rates, s.body_rates, atol=1e-5 * max(1, np.abs(rates).max()))
    acc = (sp.body_rates - sm.body_rates) / (2 * h)
    assert np.allclose(acc, s.angular_acceleration, atol=1e-4 * max(1, np.abs(acc).max()))
    # Newton: m a = u1 z_B - m g z_W
    a = traj(tau, 2)
    f = s.thrust[:, None] * s.rotation[:, :, 2] - np.array([0, 0, 0.5 * 9.81])
    assert np.allclose(f / 0.5, a, atol=1e-9)


def test_hover_needs_weight_and_no_rotation():
    C = np.zeros((1, 6, 3))
    C[0, 0] = [1.0, 2.0, 3.0]
    s = flat_state(PiecewisePolynomial(Basis("legendre", 5), C, [1.0]), np.linspace(0, 1, 5))
    assert np.allclose(s.thrust, 0.5 * 9.81)
    assert np.allclose(s.rotation, np.eye(3)) and np.allclose(s.body_rates, 0)


def test_scene_regions_hold_their_seeds_and_avoid_obstacles():
    for scene in (scenes.simple(), scenes.forest(), scenes.office()):
        regs = scene.grow_regions()
        assert len(regs) == scene.n_regions
        for seed, R in zip(scene.seeds, regs):
            assert R.contains(seed)
        obstacle_polys = scene.obstacle_polytopes
        rng = np.random.default_rng(0)
        for R in regs:
            pts = rng.dirichlet(np.ones(len(R.vertices)), 200) @ R.vertices
            for O in obstacle_polys:
                assert np.all(O.violation(pts) >= -1e-9)


def test_cli_writes_png_and_verified_json(tmp_path):
    from contactmip.app.cli import main
    code = main(["uav", "--scene", "simple", "--degree", "1", "--out", str(tmp_path)])
    assert code == 0
    report = json.loads((tmp_path / "simple-deg1-seed0.json").read_text())
    entry = report["results"]["degree 1"]
    assert entry["verify"]["ok"] and entry["status"] == "optimal"
    assert (tmp_path / "simple-deg1-seed0.png").stat().st_size > 1000


@pytest.mark.slow
def test_forest_plan_verifies():
    scene = scenes.forest()
    regs = scene.grow_regions()
    res = plan(regs, scene.boundary, PlannerOptions(pieces=scene.pieces, radius=scene.radius,
                                                    time_limit=600))
    assert res.verify().ok


def test_cli_smooth_writes_the_min_snap_plan_verified(tmp_path):
    """`uav --smooth` (the demo's command) adds the degree-5 min-snap re-solve, verified, and its
    plan files."""
    from contactmip.app.cli import main
    code = main(["uav", "--scene", "simple", "--degree", "3", "--smooth", "--out", str(tmp_path)])
    assert code == 0
    report = json.loads((tmp_path / "simple-deg3-seed0.json").read_text())
    assert set(report["results"]) == {"degree 3", "degree 5 (min snap)"}
    assert all(e["verify"]["ok"] for e in report["results"].values())
    assert sorted(p.name for p in tmp_path.glob("*plan.json")) == [
        "simple-deg3-seed0-plan.json", "simple-deg3-seed0-snap-plan.json"]
