"""The region-assignment MIP (thesis 3.2.2-3.2.6) against independent checks: exact verify,
endpoints for degree 1, enumeration of every assignment (each a convex problem), SOS exactness
where control points are conservative, typed errors for worlds without a plan."""
import itertools

import numpy as np
import pytest

from contactmip.geometry import Polytope
from contactmip.geometry.batch import bounding_box
from contactmip.mip import BackendUnavailable, backend_available
from contactmip.uav import (BoundaryConditions, DisconnectedRegionsError, InfeasiblePlanError,
                            PlannerOptions, StartOutsideRegionsError, plan, solve_fixed)
from contactmip.uav.basis import Basis
from contactmip.uav.formulation import shrink

L_WORLD = [Polytope.from_box([0, 0], [10, 2]), Polytope.from_box([8, 0], [10, 10])]
L_BC = BoundaryConditions([1, 1], [9, 9])


def enumerate_assignments(regions, bc, opts):
    """Best objective over all region assignments, each solved on its own (Clarabel SDP)."""
    space = opts.space(bc.dim)
    used = shrink(regions, opts.radius)
    opts = opts.for_world(bounding_box(used))      # the bounds plan() uses
    best = np.inf
    for a in itertools.product(range(len(regions)), repeat=opts.pieces):
        sol = solve_fixed(space, bc, [(j, used[r].A, used[r].b) for j, r in enumerate(a)],
                          opts.smoothness, opts.order, opts.cost_weight,
                          opts.coefficient_bound, opts.multiplier_bound)
        if sol.status == "optimal":
            best = min(best, sol.objective)
    return best


@pytest.mark.parametrize("degree, pieces", [(1, 3), (3, 4)])
def test_tiny_world_matches_enumeration(degree, pieces):
    opts = PlannerOptions(method="sos", degree=degree, pieces=pieces, gap=1e-6)
    res = plan(L_WORLD, L_BC, opts)
    assert res.settings["backend"] == ("bnb" if degree == 1 else "scip")  # the default by degree
    assert res.verify().ok
    best = enumerate_assignments(L_WORLD, L_BC, opts)
    assert res.objective == pytest.approx(best, rel=1e-4)
    assert res.bound <= best * (1 + 1e-4)


def test_degree1_pieces_are_checked_by_their_endpoints():
    res = plan(L_WORLD, L_BC, PlannerOptions(degree=1, pieces=4, gap=1e-6))
    traj = res.trajectory
    start, end = traj.end_derivatives(0)
    for j, r in enumerate(res.assignment):
        R = res.regions[r]
        worst_end = max(R.violation(start[j])[0], R.violation(end[j])[0])
        assert worst_end <= 1e-9
        assert res.verify()[f"piece {j}"].value == pytest.approx(worst_end, abs=1e-12)


def test_unpolished_solver_output_verifies_and_checks():
    res = plan(L_WORLD, L_BC, PlannerOptions(method="sos", degree=3, pieces=4, polish=False))
    rep = res.verify(tol=1e-5)
    assert rep.ok, rep
    assert res.stats["check"]
    assert res.gap <= 0.01 + 1e-9


def test_degree3_curve_inside_while_control_polygon_leaves_region_is_accepted():
    """x(t) = 1 - 0.5((2t-1)^2 + 0.05) <= 0.975 inside x <= 1, but its Bernstein control
    points exceed 1: exact SOS accepts it (control-point conditions would not)."""
    x = np.array([1 - 0.5 * 1.05, 2.0, -2.0, 0.0])          # power coefficients, cubic 0 term
    y = np.array([0.0, 0.3, 0.0, 0.0])
    p = np.stack([x, y], axis=1)
    to_bern = np.array([[1, 0, 0, 0], [1, 1 / 3, 0, 0], [1, 2 / 3, 1 / 3, 0], [1, 1, 1, 1]])
    assert (to_bern @ x).max() > 1.0                        # the control polygon leaves x <= 1
    box = Polytope.from_box([-1, -1], [1, 1])
    d = [np.polynomial.polynomial.polyder(p[:, i], k) for i in range(2) for k in range(3)]
    ev = lambda c, t: np.polynomial.polynomial.polyval(t, c)
    start = [np.array([ev(d[k], 0), ev(d[3 + k], 0)]) / 0.5 ** k for k in range(3)]
    goal = [np.array([ev(d[k], 1), ev(d[3 + k], 1)]) / 0.5 ** k for k in range(3)]
    bc = BoundaryConditions(start[0], goal[0], start[1], start[2], goal[1], goal[2])
    res = plan([box], bc, PlannerOptions(method="sos", degree=3, pieces=1, gap=1e-6))
    assert res.verify().ok
    assert np.allclose(res.trajectory.power[0], p, atol=1e-6)


def test_bases_give_the_same_optimum():
    """Degree 1, 2 pieces: the corner point c minimises 0.01 (|c - s|^2 + |g - c|^2) over the
    overlap [8, 10] x [0, 2], i.e. the projection of (s + g) / 2 = (5, 5): c = (8, 2)."""
    expected = 0.01 * (np.sum((np.array([8, 2]) - L_BC.start) ** 2)
                       + np.sum((L_BC.goal - np.array([8, 2])) ** 2))
    for kind in ("legendre", "monomial"):
        res = plan(L_WORLD, L_BC, PlannerOptions(degree=1, pieces=2, basis=kind, gap=1e-6))
        assert res.verify().ok
        assert res.trajectory.basis == Basis(kind, 1)
        assert res.objective == pytest.approx(expected, rel=1e-6)


def test_gurobi_oracle_agrees_on_a_small_model():
    if not backend_available("gurobi"):
        pytest.skip("gurobi not installed")
    opts = PlannerOptions(degree=1, pieces=3, gap=1e-6)
    try:
        g = plan(L_WORLD, L_BC, PlannerOptions(degree=1, pieces=3, gap=1e-6, backend="gurobi"))
    except BackendUnavailable as err:
        pytest.skip(str(err))
    s = plan(L_WORLD, L_BC, opts)
    assert g.objective == pytest.approx(s.objective, rel=1e-5)


def test_start_outside_every_region_raises():
    with pytest.raises(StartOutsideRegionsError, match="start"):
        plan(L_WORLD, BoundaryConditions([5, 5], [9, 9]), PlannerOptions(degree=1))
    with pytest.raises(StartOutsideRegionsError, match="radius"):     # inside, but not by 1.5
        plan(L_WORLD, L_BC, PlannerOptions(degree=1, radius=1.5))


def test_disconnected_regions_raise():
    apart = [Polytope.from_box([0, 0], [4, 2]), Polytope.from_box([6, 0], [10, 2])]
    with pytest.raises(DisconnectedRegionsError, match="no chain"):
        plan(apart, BoundaryConditions([1, 1], [9, 1]), PlannerOptions(degree=1))
    with pytest.raises(DisconnectedRegionsError, match="pieces"):
        plan(L_WORLD, L_BC, PlannerOptions(degree=1, pieces=1))


def test_dynamically_infeasible_world_raises():
    """Start and goal in one corridor, but the start velocity leaves it faster than a cubic
    within the coefficient bounds can turn; the one assignment's convex problem agrees."""
    bc = BoundaryConditions([1, 1], [9, 1], start_velocity=[0, 40])
    corridor = [Polytope.from_box([0, 0], [10, 2])]
    opts = PlannerOptions(method="sos", degree=3, pieces=4)
    assert enumerate_assignments(corridor, bc, opts) == np.inf
    with pytest.raises(InfeasiblePlanError, match="no trajectory"):
        plan(corridor, bc, opts)


def test_three_cubic_pieces_are_one_spline():
    """3 C2 cubic pieces with fixed end states are fully determined (12 rows, 12 unknowns per
    axis): the L world then has no plan, found by the solver and by enumeration alike."""
    opts = PlannerOptions(method="sos", degree=3, pieces=3)
    assert enumerate_assignments(L_WORLD, L_BC, opts) == np.inf
    with pytest.raises(InfeasiblePlanError):
        plan(L_WORLD, L_BC, opts)


def test_verify_catches_a_violation():
    res = plan(L_WORLD, L_BC, PlannerOptions(method="sos", degree=3, pieces=4, gap=1e-4))
    traj = res.trajectory
    traj.coefficients[1, 2, 1] += 0.5                      # bend the middle piece
    rep = res.verify()
    assert "piece 1" in rep.failures and rep["piece 1"].value > 1e-3
    assert rep["piece 0"].ok and rep["piece 2"].ok and not rep["continuity"].ok  # the bend
    assert rep["piece 1"].detail.startswith("region")


def test_splits_cover_the_chain_in_order():
    from contactmip.uav.formulation import splits
    out = splits([3, 1, 2], 6, 100)
    assert len(out) == 10                                    # C(5, 2) compositions
    for a in out:
        assert a.size == 6 and a[0] == 3 and a[-1] == 2
        runs = [int(r) for i, r in enumerate(a) if i == 0 or r != a[i - 1]]
        assert runs == [3, 1, 2]


def test_warm_start_gives_the_same_optimum():
    cold = plan(L_WORLD, L_BC, PlannerOptions(method="sos", degree=3, pieces=4, gap=1e-6, warm_start_tries=0))
    warm = plan(L_WORLD, L_BC, PlannerOptions(method="sos", degree=3, pieces=4, gap=1e-6))
    assert warm.stats["warm_start"] in ("accepted", "rejected")
    assert warm.objective == pytest.approx(cold.objective, rel=1e-5)


@pytest.mark.parametrize("degree", [1, 3])
def test_hull_disjunction_and_no_implied_rows_reach_the_same_optimum(degree):
    base = dict(method="sos", degree=degree, pieces=4, gap=1e-6, warm_start_tries=0)
    ref = plan(L_WORLD, L_BC, PlannerOptions(**base))
    for variant in (dict(disjunction="hull"), dict(implied=False)):
        res = plan(L_WORLD, L_BC, PlannerOptions(**base, **variant))
        assert res.verify().ok
        assert res.objective == pytest.approx(ref.objective, rel=1e-5)
