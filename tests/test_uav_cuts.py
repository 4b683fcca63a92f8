"""Planning by sampled-time cuts (contactmip.uav.cuts) against the independent references: the
enumeration of every assignment (each one's SOS program solved on its own), the SOS
mixed-integer model of the thesis, and the exact check of every face polynomial."""
import numpy as np
import pytest

from contactmip.geometry import Polytope
from contactmip.uav import BoundaryConditions, InfeasiblePlanError, PlannerOptions, plan
from contactmip.uav.cuts import Containment, violated_times
from contactmip.uav.trajectory import face_extrema

from test_uav_planner import L_BC, L_WORLD, enumerate_assignments


def cuts(**kw) -> PlannerOptions:
    return PlannerOptions(method="cuts", **kw)


@pytest.mark.parametrize("degree, pieces", [(1, 3), (2, 4), (3, 4), (5, 3)])
def test_cuts_match_enumeration_of_assignments(degree, pieces):
    """Degree 5 too: the cuts need no Gram matrices in the mixed-integer model."""
    opts = cuts(degree=degree, pieces=pieces, gap=1e-4)   # bnb proves ~5e-6 at best
    res = plan(L_WORLD, L_BC, opts)
    assert res.status == "optimal" and res.verify().ok
    best = enumerate_assignments(L_WORLD, L_BC, opts)
    assert best * (1 - 1e-6) <= res.objective <= best * (1 + 1e-4)
    assert res.bound <= best * (1 + 1e-6)
    assert all(r["master_bound"] <= best * (1 + 1e-6) for r in res.stats["rounds"])


def test_endpoint_samples_need_rounds_of_cuts_and_reach_the_optimum():
    """From the endpoints only, the master's quintics leave the L (its plan is cheaper than any
    safe one); the loop adds the times of the worst faces until the bounds meet."""
    opts = cuts(degree=5, pieces=3, gap=1e-4, samples=2)
    res = plan(L_WORLD, L_BC, opts)
    rounds = res.stats["rounds"]
    assert len(rounds) > 1 and sum(r["cuts"] for r in rounds) > 0
    assert rounds[0]["master"] < rounds[-1]["objective"] * (1 - 1e-4)   # the first one cheated
    assert res.status == "optimal" and res.verify().ok
    best = enumerate_assignments(L_WORLD, L_BC, opts)
    assert best * (1 - 1e-6) <= res.objective <= best * (1 + 1e-4)
    assert all(r["master_bound"] <= best * (1 + 1e-6) for r in rounds)


def test_violated_times_are_the_maxima_of_the_faces():
    """Items of different polytopes (their faces checked in one call), against dense sampling."""
    rng = np.random.default_rng(3)
    box = Polytope.from_box([-1, -1], [1, 1])
    tri = Polytope(np.array([[0.0, -1.0], [-1.0, 0.0], [1.0, 1.0]]) / [[1], [1], [np.sqrt(2)]],
                   np.array([1.0, 1.0, 0.5]))
    opts = cuts(degree=3, pieces=2)
    space = opts.space(2)
    t = np.linspace(0, 1, 20001)
    found = 0
    for trial in range(6):
        x = rng.normal(scale=1.5, size=space.nvar)
        traj = space.trajectory(x)
        items = [Containment((0, 0), 0, box.A, box.b), Containment((1, 0), 0, tri.A, tri.b),
                 Containment((0, 1), 1, box.A, box.b), Containment((1, 1), 1, tri.A, tri.b)]
        out = violated_times(traj, items)
        for k, it in enumerate(items):
            vals = (traj.power[it.piece].T @ np.vander(t, 4, increasing=True).T).T @ it.A.T - it.b
            if vals.max() > 1e-7:
                i = np.unravel_index(np.argmax(vals), vals.shape)
                assert abs(out[k] - t[i[0]]) < 1e-3
                worst, where = face_extrema(traj.power[it.piece], it.A, it.b)
                assert worst.max() == pytest.approx(vals.max(), abs=1e-6)
                found += 1
            else:
                assert k not in out
    assert found >= 4
    x = rng.normal(scale=1.5, size=space.nvar)
    traj = space.trajectory(x)
    # the sample rows give a' P_j(t) at the times asked for
    R = space.sample_rows(1, box.A, [0.25, 0.8])
    pos = traj(np.array([0.25, 0.8]) * 0.5 + 0.5)          # piece 1 runs over [0.5, 1] s
    assert np.allclose(R @ x, (pos @ box.A.T).reshape(-1))


def test_cuts_accept_a_curve_whose_control_polygon_leaves():
    """The exactness case of test_uav_planner, through the cut loop."""
    x = np.array([1 - 0.5 * 1.05, 2.0, -2.0, 0.0])
    y = np.array([0.0, 0.3, 0.0, 0.0])
    p = np.stack([x, y], axis=1)
    d = [np.polynomial.polynomial.polyder(p[:, i], k) for i in range(2) for k in range(3)]
    ev = np.polynomial.polynomial.polyval
    start = [np.array([ev(0, d[k]), ev(0, d[3 + k])]) / 0.5 ** k for k in range(3)]
    goal = [np.array([ev(1, d[k]), ev(1, d[3 + k])]) / 0.5 ** k for k in range(3)]
    bc = BoundaryConditions(start[0], goal[0], start[1], start[2], goal[1], goal[2])
    res = plan([Polytope.from_box([-1, -1], [1, 1])], bc, cuts(degree=3, pieces=1, gap=1e-6))
    assert res.verify().ok
    assert np.allclose(res.trajectory.power[0], p, atol=1e-6)


def test_worlds_without_a_plan_raise():
    corridor = [Polytope.from_box([0, 0], [10, 2])]
    fast = BoundaryConditions([1, 1], [9, 1], start_velocity=[0, 40])
    with pytest.raises(InfeasiblePlanError, match="sampled relaxation"):
        plan(corridor, fast, cuts(degree=3, pieces=4))
    with pytest.raises(InfeasiblePlanError):
        plan(L_WORLD, L_BC, cuts(degree=3, pieces=3))


def test_a_time_limit_returns_the_warm_start_with_a_valid_bound():
    res = plan(L_WORLD, L_BC, cuts(degree=3, pieces=4, time_limit=1e-4))
    assert res.status == "time_limit"
    assert res.trajectory is not None and res.verify().ok   # the warm start's plan
    best = enumerate_assignments(L_WORLD, L_BC, cuts(degree=3, pieces=4))
    assert res.bound <= best and res.objective >= best * (1 - 1e-6)


def test_a_cut_at_a_time_already_sampled_stops_the_loop(monkeypatch):
    """If the master's plan leaves its region only where it is already sampled (its solver's
    tolerance), no cut can help: the loop must stop with what it has, not spin."""
    import contactmip.uav.cuts as cuts_module
    monkeypatch.setattr(cuts_module, "violated_times",
                        lambda traj, items: {k: 0.0 for k in range(len(items))})
    res = plan(L_WORLD, L_BC, cuts(degree=3, pieces=4, gap=0.0))
    assert res.status == "stalled" and "stalled" in res.message
    assert len(res.stats["rounds"]) == 1
    assert res.trajectory is not None and res.verify().ok and res.bound <= res.objective
