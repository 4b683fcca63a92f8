"""`contactmip footsteps` on bad input: refused with exit 2 and a message naming what to fix,
before any solve; scenes far from the origin or with far goals are solved, not declared
infeasible, and their costs are recomputed here from the steps."""
import copy
import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import json_strategies
from cli_runner import expect_refusal
from contactmip.footsteps import (FootstepProblem, FootstepProblemError, FootstepSolveError,
                                  Region, plan_footsteps)
from contactmip.footsteps import planner as planner_module
from contactmip.footsteps.robot import RobotParams
from contactmip.mip import Result

BOX = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
SCENE = {"regions": [{"A": BOX, "b": [2, 2, 2, 2]}],
         "start": {"right": [0, -0.15, 0, 0], "left": [0, 0.15, 0, 0]}, "goal": [1, 0, 0, 0],
         "n_steps": 4}

ARGS = [  # (options, message fragment)
    (["--gap", "-1"], "--gap: -1 is not a relative gap in [0, 1)"),
    (["--gap", "nan"], "--gap: 'nan' is not a finite number"),
    (["--gap", "2"], "--gap: 2 is not a relative gap"),
    (["--time-limit", "0"], "--time-limit: 0 is outside [0.001, 1000000000.0]"),
    (["--time-limit", "1e300"], "--time-limit: 1e+300 is outside"),
    (["--time-limit", "-1"], "--time-limit: -1 is outside"),
    (["--time-limit", "nan"], "'nan' is not a finite number"),
    (["--time-limit", "inf"], "'inf' is not a finite number"),
    (["--backend", "foo"], "invalid choice: 'foo'"),
    (["--backend", "bnb"], "invalid choice: 'bnb'"),
    (["--steps", "0"], "--steps: 0 is outside [2, 100]"),
    (["--steps", "1"], "--steps: 1 is outside"),
    (["--steps", "-3"], "--steps: -3 is outside"),
    (["--steps", "1000"], "--steps: 1000 is outside"),
    (["--steps", "four"], "'four' is not an integer"),
    (["--seed", "-1"], "--seed: -1 must be at least 0"),
    (["--scene", "nope.json"], "neither one of random, pedestal, gap, cinderblocks"),
    (["--pedestal", "tall"], "invalid choice: 'tall'"),
    (["--variant", "2015"], "invalid choice: '2015'"),
]


def edit(**changes):
    d = copy.deepcopy(SCENE)
    for path, value in changes.items():
        *keys, last = path.split("__")
        node = d
        for k in keys:
            node = node[int(k)] if isinstance(node, list) else node[k]
        node[last] = value
    return d


FILES = [  # (file contents, message fragment)
    ("{not json", "not JSON"),
    ("", "not JSON"),
    ([1, 2, 3], "a scene is a JSON object"),
    (edit(regions="abc"), '"regions" must be a list'),
    (edit(regions=[]), "at least one Region"),
    (edit(regions=[5]), "a region must be"),
    (edit(regions__0__A="x"), "region A: expected numbers"),
    (edit(regions__0__A=[[1, 0], [0, 1, 0]]), "region A: expected numbers of one shape"),
    (edit(regions__0__b=["a", "b", "c", "d"]), "region b: expected numbers"),
    (edit(regions__0__b=None), "region b: expected numbers"),
    (edit(regions__0__normal=[0, 0, 0]), "region normal is zero"),
    (edit(regions__0__normal=[1, 0, 0]), "plane is vertical"),
    (edit(regions__0__colour="red"), "region: unknown fields ['colour']"),
    (edit(regions__0__A=[[1, 0, 0]], regions__0__b=[1]), "unbounded"),
    (edit(regions__0__b=[-1, -1, -1, -1]), "outside every safe region"),
    (edit(start=[0, 0, 0, 0]), '"start" must be'),
    (edit(start__right=[0, 0]), "start_right: expected shape (4,)"),
    (edit(start__right=[10, 0, 0, 0]), "start right foot [10.0, 0.0, 0.0, 0.0] is outside"),
    (edit(goal="here"), "goal: expected numbers"),
    (edit(goal=[float("nan"), 0, 0, 0]), "goal: NaN or infinite"),
    (edit(n_steps="five"), "n_steps must be an integer in [2, 100], got 'five'"),
    (edit(n_steps=4.5), "n_steps must be an integer in [2, 100], got 4.5"),
    (edit(n_steps=10**400), "n_steps must be an integer in [2, 100], got 1000"),
    (edit(n_steps=-2**63 - 1), "n_steps must be an integer in [2, 100], got -9223372036854775809"),
    (edit(goal_tolerance=-2**63 - 1), "goal_tolerance must be a positive number"),
    (edit(n_steps=None), "n_steps must be an integer"),
    (edit(n_steps=True), "n_steps must be an integer"),
    (edit(nstep=3), "unknown fields ['nstep']"),
    (edit(goal_tolerance="x"), "goal_tolerance must be a positive number"),
    (edit(goal_tolerance=-1), "goal_tolerance must be a positive number"),
    (edit(first="middle"), "first must be 'right' or 'left'"),
    (edit(name={"a": 1}), '"name" must be a JSON string'),
    (edit(robot=[1]), '"robot" must be a JSON object'),
    (edit(robot={"radii": "a"}), "robot: radii must be numbers"),
    (edit(robot={"radii": [-1, 1]}), "radii must be positive"),
    (edit(robot={"circles": "ab"}), "robot: circles must be numbers"),
    (edit(robot={"dz": [float("nan"), 0.2]}), "robot: dz holds NaN"),
    (edit(robot={"yaw_step": [0, float("inf")]}), "robot: yaw_step holds NaN or infinite"),
    (edit(robot={"trim_to": 5}), "trim_to must be one of"),
    (edit(robot={"nom_forward_step": "x"}), "robot: nom_forward_step must be numbers"),
    (edit(robot={"foot_offset": float("nan")}), "robot: foot_offset holds NaN"),
    (edit(robot={"speed": 1}), "robot: unknown fields ['speed']"),
    (edit(weights=[1, 2]), '"weights" must be a JSON object'),
    (edit(weights={"relative": "abcd"}), "weights: relative must be numbers"),
    (edit(weights={"relative": [1, 1, 1, -1]}), "four finite non-negative numbers"),
    (edit(weights={"trim": "x"}), "weights: trim must be numbers"),
]


@pytest.mark.parametrize("options, fragment", ARGS, ids=[" ".join(a) for a, _ in ARGS])
def test_bad_option_is_refused(options, fragment, tmp_path, capsys):
    expect_refusal(["footsteps", *options, "--no-plot", "--out", tmp_path], fragment, capsys)
    assert not (tmp_path / "plan.json").exists()


@pytest.mark.parametrize("contents, fragment", FILES, ids=[f for _, f in FILES])
def test_bad_scene_file_is_refused(contents, fragment, tmp_path, capsys):
    path = tmp_path / "scene.json"
    path.write_text(contents if isinstance(contents, str) else json.dumps(contents))
    expect_refusal(["footsteps", "--scene", path, "--no-plot", "--out", tmp_path / "out"],
                   fragment, capsys)
    assert not (tmp_path / "out" / "plan.json").exists()


def test_paths_that_are_not_files_or_writable_folders(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    expect_refusal(["footsteps", "--scene", tmp_path, "--out", tmp_path / "o"],
                   "cannot read scene file", capsys)
    expect_refusal(["footsteps", "--out", blocker / "sub"], "is not writable", capsys)
    expect_refusal(["footsteps", "--save-scene", tmp_path, "--out", tmp_path / "o"],
                   "is a folder", capsys)
    expect_refusal(["footsteps", "--save-scene", blocker / "s.json", "--out", tmp_path / "o"],
                   "cannot write the scene", capsys)


json_values = json_strategies.json_values(5, 3)


@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(["regions", "start", "goal", "robot", "weights", "n_steps",
                              "goal_tolerance", "first", "name", "regions__0__A",
                              "regions__0__b", "regions__0__normal", "start__left"]),
       value=json_values)
def test_any_json_in_a_field_is_a_scene_or_a_typed_error(field, value):
    try:
        FootstepProblem.from_dict(edit(**{field: value}))
    except FootstepProblemError as err:
        assert str(err)
    except Exception as err:       # only the start being outside every region is not input error
        assert type(err).__name__ == "FootstepInfeasible", repr(err)


def true_cost(plan):
    """The thesis 2.2.4 objective recomputed from the plan's steps (trim to initial: the
    trimmed steps are the first, on the start feet)."""
    pb = plan.problem
    N, W = pb.n_steps, pb.weights
    used = [s.pose for s in plan.steps[2:]]
    f = [pb.start(pb.foot_of(0)), pb.start(pb.foot_of(1))]
    f += [pb.start(pb.foot_of(j)) for j in range(2, 2 + N - len(used))] + used
    f = np.array(f)
    w = np.tile(np.asarray(W.relative, float), (N, 1))
    w[-1] = W.relative_final
    cost = float(np.sum(w * (f[2:] - f[1:-1]) ** 2))
    for j in (N, N + 1):
        cost += float(np.sum(np.asarray(W.goal) * (f[j] - pb.goal_foot(pb.foot_of(j))) ** 2))
    return cost + W.trim_reward(pb.robot) * len(used)


def wide_scene(goal_x, offset=0.0):
    """The issue's scene: two regions +-5e8 m wide (one raised 0.1 m), start feet at x = offset."""
    half = 5e8
    regions = (Region.box([offset - half, -half], [offset + half, half]),
               Region.box([offset - half, -half], [offset + half, half], z=0.1))
    return FootstepProblem(regions, np.array([offset, -0.15, 0, 0]),
                           np.array([offset, 0.15, 0, 0]),
                           np.array([offset + goal_x, goal_x, 0.0, 0.0]), n_steps=4)


@pytest.mark.parametrize("goal", [1.0, 1e4, 3e8])
def test_far_goals_in_wide_regions_are_planned_not_declared_infeasible(goal):
    """SCIP 'proved infeasible' the 3e8 m goal, and at 1e4 m the 0.1 % gap was met by standing
    still: the goal cost's constant dominated the objective."""
    plan = plan_footsteps(wide_scene(goal), time_limit=30)
    assert plan.status == "optimal" and plan.verify().ok
    assert plan.objective == pytest.approx(true_cost(plan), rel=1e-9)
    assert plan.bound <= plan.objective * (1 + 1e-9)
    if goal > 10:                               # out of reach: walk as far towards it as possible
        assert plan.n_moves == 4 and plan.steps[-1].pose[0] > 1.0


def test_a_scene_far_from_the_origin_plans_as_at_the_origin():
    """4e8 m from the origin the 0.3 m steps sat in the 9th digit: 'optimal' was 2.5 % worse."""
    near = plan_footsteps(wide_scene(1.0), time_limit=30)
    far = plan_footsteps(wide_scene(1.0, offset=4e8), time_limit=30)
    assert far.verify().ok and far.status == "optimal"
    assert far.objective == pytest.approx(near.objective, rel=1e-6)
    np.testing.assert_allclose(far.poses - [4e8, 0, 0, 0], near.poses, atol=1e-5)


def test_an_infeasibility_claim_is_checked_against_standing_still(monkeypatch):
    def claims_infeasible(std, *args, **kw):
        return Result(status="infeasible", objective=np.inf, bound=np.inf, backend="scip",
                      std=std, message="presolve")
    monkeypatch.setattr(planner_module, "solve", claims_infeasible)
    with pytest.raises(FootstepSolveError, match="standing still is a feasible plan"):
        plan_footsteps(wide_scene(1.0))
    # with the last variant's trim to the final pose standing still need not be feasible, but
    # here it is (the start stance is reachable), so the claim is refused the same way
    with pytest.raises(FootstepSolveError, match="standing still"):
        plan_footsteps(wide_scene(1.0).with_(robot=RobotParams.nov2014()))


@pytest.mark.parametrize("kw, fragment", [
    ({"gap": float("nan")}, "gap must be"), ({"gap": -1.0}, "gap must be"), ({"gap": 1.0}, "gap"),
    ({"time_limit": 0.0}, "time_limit must be"), ({"time_limit": float("nan")}, "time_limit"),
    ({"time_limit": 1e300}, "time_limit")])
def test_plan_footsteps_names_a_bad_solve_setting(kw, fragment):
    with pytest.raises(FootstepProblemError, match=fragment):
        plan_footsteps(wide_scene(1.0), **kw)
