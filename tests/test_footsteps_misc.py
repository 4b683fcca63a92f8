"""Footstep parameters, the sin/cos approximation check, files, CLI and receding horizon."""
import json

import numpy as np
import pytest

from contactmip.app.cli import main
from contactmip.footsteps import (FootstepProblem, FootstepProblemError, Region, RobotParams,
                                  check_reachability_approximation, random_stepping_stones)
from contactmip.footsteps.planner import plan_footsteps
from contactmip.footsteps.receding import receding_horizon
from contactmip.footsteps.robot import circles_from_step_limits
from contactmip.footsteps.scenes import START_LEFT, START_RIGHT
from contactmip.footsteps.trig import SharedSectors, approx_cos_sin, cos_sectors, sin_sectors


def test_sector_breakpoints_are_the_original_ones():
    np.testing.assert_allclose(cos_sectors().hi[:-1], [-2.5708, -0.5708, 0.5708, 2.5708], atol=1e-4)
    np.testing.assert_allclose(sin_sectors().hi[:-1], [-2.1416, -1.0, 1.0, 2.1416], atol=1e-4)
    for yaw in np.arange(-2, 3) * np.pi / 2:  # exact at multiples of pi/2 (Fig. 2-4)
        for c, s in approx_cos_sin(yaw):
            assert (c, s) == pytest.approx((np.cos(yaw), np.sin(yaw)), abs=1e-12)
    sh = SharedSectors.build()
    grid = np.linspace(-np.pi, np.pi, 1001)
    for yaw in grid:  # the refinement reproduces the separate tangent lines
        for shared, separate in ((sh.sin, sin_sectors()), (sh.cos, cos_sectors())):
            values = separate.values(yaw)
            for l in shared.containing(yaw):
                v = shared.slope[l] * yaw + shared.icept[l]
                assert np.min(np.abs(values - v)) < 1e-12


def test_july_circles_never_exceed_the_exact_set_but_step_limit_circles_do():
    assert check_reachability_approximation(RobotParams()).ok
    later = check_reachability_approximation(RobotParams.nov2014())
    assert not later.ok and later.value > 0.01


def test_circles_from_atlas_step_limits():
    centres, radii = circles_from_step_limits(0.35, 0.20, 0.18, 0.38)
    np.testing.assert_allclose(centres, [[0.15, 0.13], [0.15, 0.43]], atol=1e-12)
    np.testing.assert_allclose(radii, [0.25, 0.25])
    with pytest.raises(FootstepProblemError):
        circles_from_step_limits(0.35, 0.2, 0.4, 0.3)


def test_typed_errors_name_the_problem():
    with pytest.raises(FootstepProblemError, match="m x 3"):
        Region(np.ones((3, 2)), np.ones(3))
    with pytest.raises(FootstepProblemError, match="unbounded"):
        FootstepProblem((Region(np.array([[1.0, 0, 0]]), np.array([1.0])),), START_RIGHT,
                        START_LEFT, np.zeros(4)).regions[0].bounds
    with pytest.raises(FootstepProblemError, match="unknown fields"):
        RobotParams.from_dict({"legs": 3})


def test_scene_file_round_trip_and_cli(tmp_path):
    pb = random_stepping_stones(np.random.default_rng(4), n_regions=5, n_steps=3)
    path = tmp_path / "scene.json"
    pb.save(path)
    back = FootstepProblem.load(path)
    assert len(back.regions) == 5 and back.n_steps == 3
    np.testing.assert_allclose(back.goal, pb.goal)
    out = tmp_path / "out"
    assert main(["footsteps", "--scene", str(path), "--out", str(out)]) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert (out / "plan.png").stat().st_size > 1000
    assert plan["verify"]["ok"] and plan["status"] == "optimal"
    assert [s["foot"] for s in plan["steps"][:2]] in (["right", "left"], ["left", "right"])
    assert plan["robot"]["circles"][0] == {"center": [0.0, -0.15], "radius": 0.55}
    assert plan["robot"]["yaw_step"] == pytest.approx([0.0, np.pi / 8])
    saved = tmp_path / "pedestal.json"
    assert main(["footsteps", "--scene", "pedestal", "--steps", "3", "--save-scene", str(saved),
                 "--out", str(tmp_path / "p"), "--no-plot"]) == 0
    assert len(json.loads(saved.read_text())["regions"]) == 5


def test_receding_horizon_walks_a_corridor_to_the_goal():
    corridor = (Region.box([-0.4, -0.4], [1.0, 0.4]), Region.box([1.0, -0.4], [2.0, 0.4], z=0.1))
    pb = FootstepProblem(corridor, START_RIGHT, START_LEFT, np.array([1.5, 0.0, 0.1, 0.0]))
    res = receding_horizon(pb, horizon=4, execute=2, gap=1e-2, time_limit=20)
    report = res.verify()
    assert report.ok, report.failures
    assert res.reached
    assert len(res.solves) >= 2 and any(s["from"] == "shifted" for s in res.solves)


def test_narrow_gap_is_passed_sideways():
    """Fig. 2-8: the only way past the wall (x in [1.0, 1.2]) is turned about 90 degrees."""
    from contactmip.footsteps.terrain_scenes import narrow_gap

    plan = plan_footsteps(narrow_gap(), gap=1e-2, time_limit=60)
    assert plan.status == "optimal" and plan.verify().ok
    poses = np.array([s.pose for s in plan.steps])
    at_wall = poses[(poses[:, 0] >= 1.0) & (poses[:, 0] <= 1.2)]
    assert len(at_wall) and np.all(np.abs(at_wall[:, 3]) >= 1.2)
    assert poses[-1, 0] > 1.2 + 0.3
