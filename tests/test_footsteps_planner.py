"""Footstep MIQCQP: plans re-checked with exact sin/cos, tiny instances against enumeration."""
import itertools

import numpy as np
import pytest

from contactmip.footsteps import (CostWeights, FootstepInfeasible, FootstepProblem,
                                  FormulationOptions, Region, RobotParams, build_model,
                                  plan_footsteps, random_stepping_stones)
from contactmip.footsteps.scenes import START_LEFT, START_RIGHT, detour_stones, square
from contactmip.mip.convex import solve_relaxation


def tiny_problem(yaw0=0.45, n_steps=3):
    """Three stones in a row, a turned start, a goal two stones ahead."""
    R = np.array([[np.cos(yaw0), -np.sin(yaw0)], [np.sin(yaw0), np.cos(yaw0)]])
    right = np.r_[R @ [0, -0.15], 0, yaw0]
    left = np.r_[R @ [0, 0.15], 0, yaw0]
    regions = (square([0.0, 0.0], 0.8), square([0.55, 0.35], 0.3), square([0.5, 0.9], 0.5))
    return FootstepProblem(regions, right, left, np.array([0.5, 0.8, 0.0, 0.9]),
                           weights=CostWeights.fig22(), n_steps=n_steps, name="tiny")


def enumerate_optimum(fm):
    """Minimum over every assignment of the one-hot groups (region-or-trim, each sector
    variable) of the convex problem with those binaries fixed."""
    std = fm.model.compile()
    ub = std.ub
    groups = []
    for k in range(fm.n_steps):
        cols = [c for c in list(fm.H.idx[:, k]) + [fm.t.idx[k]] if ub[c] > 0.5]
        groups.append(cols)
        for Z in fm.sector_vars.values():
            groups.append([c for c in Z.idx[:, k] if ub[c] > 0.5])
    all_cols = np.concatenate([fm.H.idx.ravel(), fm.t.idx.ravel()] +
                              [Z.idx.ravel() for Z in fm.sector_vars.values()])
    best, count = np.inf, 0
    for choice in itertools.product(*groups):
        fix = dict.fromkeys(all_cols.tolist(), 0.0)
        fix.update(dict.fromkeys(choice, 1.0))
        sol = solve_relaxation(std, fix=fix)
        count += 1
        if sol.status == "optimal":
            best = min(best, sol.objective)
    return best + fm.cost_offset, count  # the goal cost constant kept out of the model


@pytest.mark.parametrize("sectors", ["separate", "shared"])
def test_tiny_instance_matches_enumeration(sectors):
    pb = tiny_problem()
    fm = build_model(pb, FormulationOptions(sectors=sectors))
    best, count = enumerate_optimum(fm)
    assert count > 20 and np.isfinite(best)
    plan = plan_footsteps(pb, gap=1e-6, options=FormulationOptions(sectors=sectors))
    assert plan.verify().ok, plan.verify().failures
    assert plan.objective == pytest.approx(best, rel=1e-4, abs=1e-6)
    assert plan.bound <= best + 1e-4 * abs(best)


def test_levers_keep_the_optimum():
    """Loose (+-100 m) bounds, no symmetry breaking, shared sectors: same optimum."""
    pb = tiny_problem(n_steps=2)
    ref = plan_footsteps(pb, gap=1e-7)
    for opts in (FormulationOptions(tight_bounds=False, symmetry=False),
                 FormulationOptions(sectors="shared", symmetry=False)):
        plan = plan_footsteps(pb, gap=1e-7, options=opts, warm_start=None)
        assert plan.verify().ok
        assert plan.objective == pytest.approx(ref.objective, rel=1e-5)


def test_random_stepping_stones_plan_verifies_to_requested_gap():
    pb = random_stepping_stones(np.random.default_rng(1), n_steps=6)
    assert len(pb.regions) == 10 and pb.regions[0].contains(START_RIGHT)
    plan = plan_footsteps(pb)  # default: 0.1 % gap
    report = plan.verify()
    assert report.ok, report.failures
    assert plan.status == "optimal" and plan.gap <= 1e-3
    assert plan.steps[0].foot != plan.steps[1].foot
    assert all(a.foot != b.foot for a, b in zip(plan.steps, plan.steps[1:]))
    assert plan.n_moves >= 1


def test_mirrored_scene_gives_mirrored_plan():
    pb = random_stepping_stones(np.random.default_rng(3), n_regions=6, n_steps=4)
    a = plan_footsteps(pb, gap=1e-7)
    b = plan_footsteps(pb.mirrored(), gap=1e-7)
    assert a.verify().ok and b.verify().ok
    assert b.objective == pytest.approx(a.objective, rel=1e-5)
    flip = np.array([1.0, -1.0, 1.0, -1.0])
    swap = {"right": "left", "left": "right"}
    assert [swap[s.foot] for s in a.steps] == [s.foot for s in b.steps]
    np.testing.assert_allclose(a.poses * flip, b.poses, atol=2e-3)


def test_detour_is_taken_when_the_direct_stone_is_missing():
    direct = detour_stones(with_middle=True)
    detour = detour_stones(with_middle=False)
    p_direct = plan_footsteps(direct, gap=1e-3)
    p_detour = plan_footsteps(detour, gap=1e-3)
    assert p_direct.verify().ok and p_detour.verify().ok
    side = {s.region for s in p_detour.steps[2:]}
    assert {1, 2} <= side  # the two side stones of the detour
    assert p_detour.objective > p_direct.objective
    assert p_detour.n_moves > p_direct.n_moves
    assert 4 in {s.region for s in p_direct.steps[2:]}  # the middle stone


def test_start_outside_every_region_raises():
    with pytest.raises(FootstepInfeasible, match="start left foot"):
        FootstepProblem((square([0, -0.3], 0.4),), START_RIGHT, START_LEFT + [0, 0.5, 0, 0],
                        np.zeros(4))


def test_goal_unreachable_in_n_steps_is_proved_infeasible():
    pb = FootstepProblem((Region.box([-0.5, -0.5], [4.0, 0.5]),), START_RIGHT, START_LEFT,
                         np.array([3.0, 0.0, 0.0, 0.0]), n_steps=3, goal_tolerance=0.1)
    with pytest.raises(FootstepInfeasible, match="proved infeasible"):
        plan_footsteps(pb, warm_start=None)


def test_later_variant_trims_to_final_pose_and_verifies():
    robot = RobotParams.july2014(trim_to="final", relative_cost="nominal")
    pb = random_stepping_stones(np.random.default_rng(2), n_regions=6, n_steps=5, robot=robot)
    plan = plan_footsteps(pb, gap=1e-3)
    assert plan.verify().ok, plan.verify().failures
    # the final two steps are the last of each foot and alternate
    assert plan.steps[-1].foot != plan.steps[-2].foot


def test_regions_on_planes_fix_z():
    low = Region.box([-0.4, -0.4], [0.4, 0.25])
    high = Region.box([-0.2, 0.25], [0.4, 0.7], z=0.2)
    pb = FootstepProblem((low, high), START_RIGHT, START_LEFT, np.array([0.1, 0.45, 0.2, 0.0]),
                         n_steps=6, goal_tolerance=0.04)
    plan = plan_footsteps(pb, gap=1e-4)
    assert plan.verify().ok
    assert [s.region for s in plan.steps[-2:]] == [1, 1]
    assert all(abs(s.pose[2] - (0.2 if s.region == 1 else 0.0)) < 1e-6 for s in plan.steps)


def test_verify_names_each_broken_rule_with_its_worst_violation():
    """A solved plan, then copies broken by hand: each Check carries the violation recomputed
    here (the stones are flat at z = 0, so lifting a step by h is a plane error of h)."""
    from dataclasses import replace

    from contactmip.footsteps import Footstep, verify_plan
    from contactmip.outcome import CheckFailed

    plan = plan_footsteps(tiny_problem(), gap=1e-2)
    report = plan.verify()
    assert report.ok and report["approximation"].ok
    assert {c.name for c in report.checks} >= {"start", "region", "plane", "reach", "yaw", "dz",
                                               "feet", "regions", "approximation"}
    last = plan.steps[-1]
    lifted = plan.steps[:-1] + [Footstep(last.foot, last.pose + [0, 0, 0.4, 0], last.region)]
    bad = verify_plan(lifted, plan.problem)
    assert bad["plane"].value == pytest.approx(0.4) and bad["plane"].limit == 1e-5
    dz_up = plan.problem.robot.dz[1]
    assert bad["dz"].value >= 0.4 + (last.pose[2] - plan.steps[-2].pose[2]) - dz_up - 1e-9
    assert set(bad.failures) == {"plane", "dz"}
    with pytest.raises(CheckFailed, match="plane: 0.4"):
        bad.require()
    twice = plan.steps[:-1] + [replace(last, foot=plan.steps[-2].foot)]
    assert verify_plan(twice, plan.problem)["feet"].detail.endswith("steps in a row")
    lost = plan.steps[:-1] + [replace(last, region=None)]
    assert verify_plan(lost, plan.problem).failures == ["regions"]
