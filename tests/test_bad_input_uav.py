"""`contactmip uav` on bad input: refused with exit 2 and a message naming what to fix, before
the regions are grown; worlds of any size plan; the split enumeration no longer hangs."""
import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cli_runner import expect_refusal, run_cli_process
from contactmip.geometry import Polytope
from contactmip.uav import BoundaryConditions, InfeasiblePlanError, PlannerOptions, UAVError, plan
from contactmip.uav.formulation import splits, world_bound

ARGS = [  # (options, message fragment)
    (["--pieces", "0"], "--pieces: 0 is outside [1, 100]"),
    (["--pieces", "-1"], "--pieces: -1 is outside"),
    (["--pieces", "1000"], "--pieces: 1000 is outside"),
    (["--pieces", "six"], "'six' is not an integer"),
    (["--regions", "0"], "--regions: 0 is outside [1, 100]"),
    (["--regions", "-2"], "--regions: -2 is outside"),
    (["--obstacles", "-1", "--scene", "random"], "--obstacles: -1 is outside [0, 1000]"),
    (["--obstacles", "5000", "--scene", "random"], "--obstacles: 5000 is outside"),
    (["--obstacles", "3"], "--obstacles sets the random scene's obstacle count"),
    (["--gap", "-1"], "--gap: -1 is not a relative gap in [0, 1)"),
    (["--gap", "nan"], "--gap: 'nan' is not a finite number"),
    (["--gap", "1"], "--gap: 1 is not a relative gap"),
    (["--time-limit", "0"], "--time-limit: 0 is outside [0.001, 1000000000.0]"),
    (["--time-limit", "1e300"], "--time-limit: 1e+300 is outside"),
    (["--time-limit", "-1"], "--time-limit: -1 is outside"),
    (["--time-limit", "nan"], "'nan' is not a finite number"),
    (["--seed", "-1"], "--seed: -1 must be at least 0"),
    (["--degree", "4"], "invalid choice: 4"),
    (["--method", "milp"], "invalid choice: 'milp'"),
    (["--scene", "moon"], "invalid choice: 'moon'"),
]


@pytest.mark.parametrize("options, fragment", ARGS, ids=[" ".join(a) for a, _ in ARGS])
def test_bad_option_is_refused(options, fragment, tmp_path, capsys):
    expect_refusal(["uav", *options, "--out", tmp_path], fragment, capsys)
    assert not list(tmp_path.glob("*.json"))


GOOD_WORLD = {"lower": [0, 0], "upper": [10, 10], "obstacles": [[[3, 0], [5, 0], [5, 6], [3, 6]]],
              "start": [1, 1], "goal": [9, 2]}
WORLDS = [  # (world file text or changes to GOOD_WORLD, message fragment)
    ('{"lower": [0, 0], "upper": ', "is not valid JSON"),
    ("[1, 2, 3]", "holds a JSON object"),
    ({"goal": None}, "goal must be a list of numbers"),
    ({"lower": [0, 0, 0, 0], "upper": [1, 1, 1, 1]}, "a UAV world is 2-D or 3-D"),
    ({"upper": [10, 10, 10]}, "upper has 3 coordinates, lower 2"),
    ({"upper": [10, 0]}, "the domain is empty: upper[1] = 0"),
    ({"start": [float("nan"), 1]}, "start holds NaN"),
    ({"obstacles": [[[3, 0], [5, "x"], [5, 6]]]}, "obstacles[0] must be a list of points"),
    ({"obstacles": [[[3, 0, 0], [5, 0, 0], [5, 6, 0], [3, 6, 1]]]}, "obstacles[0] has 3-D vertices"),
    ({"obstacles": [{"lower": [1, 1], "upper": [0, 2]}]}, "obstacles[0]: upper must exceed"),
    ({"obstacles": [[[3, 0], [5, 0], [4, 0]]]}, "obstacle 0 is flat"),
    ({"start": [11, 1]}, "start.position [11.0, 1.0] lies outside the domain"),
    ({"goal": [4, 3]}, "goal.position [4.0, 3.0] lies inside obstacle 0"),
    ({"goal": [5.1, 3], "radius": 0.2}, "lies within the radius 0.2 of obstacle 0"),
    ({"start": {"position": [1, 1], "velocity": [1, 2, 3]}}, "start.velocity has 3 coordinates"),
    ({"start": {"pos": [1, 1]}}, "start has the keys position (required)"),
    ({"seeds": [[4, 1]]}, "seeds[0] [4.0, 1.0] lies outside the domain or in an obstacle"),
    ({"regions": [{"A": [[1, 0]], "b": [4]}]}, "regions[0] overlaps obstacle 0"),
    ({"regions": [{"A": [[1, 0, 0]], "b": [4]}]}, "A needs 2 columns"),
    ({"regions": [{"A": [[1, 0]], "b": [-1]}]}, "regions[0]"),
    ({"n_regions": 0}, "n_regions must be an integer in [1, 100]"),
    ({"pieces": 2.5}, "pieces must be an integer"),
    ({"radius": -1}, "radius must be a finite number >= 0"),
    ({"speed": 3}, "unknown key 'speed'"),
]


@pytest.mark.parametrize("world, fragment", WORLDS, ids=[f for _, f in WORLDS])
def test_bad_world_file_is_refused_before_the_regions(world, fragment, tmp_path, capsys):
    path = tmp_path / "world.json"
    path.write_text(world if isinstance(world, str) else json.dumps({**GOOD_WORLD, **world}))
    expect_refusal(["uav", "--world", path, "--out", tmp_path / "out"], fragment, capsys)
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").glob("*"))


def test_missing_world_file_and_clashing_options_are_refused(tmp_path, capsys):
    expect_refusal(["uav", "--world", tmp_path / "none.json", "--out", tmp_path],
                   "cannot read world file", capsys)
    path = tmp_path / "w.json"
    path.write_text(json.dumps(GOOD_WORLD))
    expect_refusal(["uav", "--world", path, "--scene", "forest"], "not allowed with argument",
                   capsys)
    expect_refusal(["uav", "--world", path, "--obstacles", "3", "--out", tmp_path],
                   "the world file has fixed obstacles", capsys)


def test_unwritable_html_is_refused_before_the_regions(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    expect_refusal(["uav", "--out", tmp_path, "--html", blocker / "view.html"], "is not writable",
                   capsys)
    expect_refusal(["uav", "--out", tmp_path, "--html", tmp_path], "is a folder", capsys)


def test_unwritable_out_is_refused_before_the_regions(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    expect_refusal(["uav", "--out", blocker / "sub"], "is not writable", capsys)


def test_too_few_pieces_for_the_chain_is_an_input_error(tmp_path, capsys):
    expect_refusal(["uav", "--pieces", "1", "--out", tmp_path], "needs 4 pieces; only 1", capsys)


def test_many_pieces_plan_within_the_time_limit(tmp_path):
    """--pieces 1000 listed C(999, 3) splits before any deadline; 100 pieces now run."""
    code, text = run_cli_process(["uav", "--pieces", "100", "--degree", "1", "--time-limit", "2",
                                  "--out", tmp_path], timeout=120)
    assert "Traceback" not in text and code in (0, 1), text


@settings(max_examples=60, deadline=None)
@given(n_pieces=st.integers(1, 9), length=st.integers(1, 9), limit=st.integers(1, 40))
def test_splits_are_the_most_even_first(n_pieces, length, limit):
    """Against the full enumeration sorted by spread (stable in lexicographic order)."""
    if length > n_pieces:
        return
    chain = list(range(10, 10 + length))
    every = sorted(itertools.combinations(range(1, n_pieces), length - 1),
                   key=lambda c: np.ptp(np.diff((0,) + c + (n_pieces,))))[:limit]
    want = [np.repeat(chain, np.diff((0,) + c + (n_pieces,))) for c in every]
    got = splits(chain, n_pieces, limit)
    assert len(got) == len(want) and all(np.array_equal(a, b) for a, b in zip(got, want))


def test_splits_of_a_thousand_pieces():
    out = splits([0, 1, 2, 3], 1000, 20)
    shares = [tuple(np.bincount(a)) for a in out]
    assert len(set(shares)) == 20 and shares[0] == (250,) * 4
    assert all(sum(s) == 1000 and min(s) >= 1 for s in shares)
    spreads = [np.ptp(s) for s in shares]
    assert spreads == sorted(spreads) and spreads[1:19] == [2] * 18   # 12 + 6 ways at spread 2


L_WORLD = [Polytope.from_box([0, 0], [10, 2]), Polytope.from_box([8, 0], [10, 10])]


@pytest.mark.parametrize("method", ["cuts", "sos"])
def test_a_world_scaled_by_k_plans_at_k_squared_the_cost(method):
    """A 300-unit world was 'no trajectory' under the fixed bound 100; positions scale by k,
    so every derivative and the cost (squared) by k^2."""
    opts = PlannerOptions(degree=1, pieces=3, gap=1e-6, method=method)
    costs = {}
    for k in (1.0, 30.0):
        regions = [Polytope(P.A, P.b * k) for P in L_WORLD]
        res = plan(regions, BoundaryConditions(np.array([1, 1]) * k, np.array([9, 9]) * k), opts)
        assert res.status == "optimal" and res.verify().ok
        costs[k] = res.objective
    assert costs[30.0] == pytest.approx(900 * costs[1.0], rel=1e-4)


def test_the_bound_is_named_when_it_cuts_off_every_plan():
    regions = [Polytope(P.A, P.b * 30) for P in L_WORLD]
    opts = PlannerOptions(degree=1, pieces=3, coefficient_bound=100.0, multiplier_bound=100.0)
    with pytest.raises(InfeasiblePlanError,
                       match=r"coefficients within \+-100 .*coefficient_bound"):
        plan(regions, BoundaryConditions([30, 30], [270, 270]), opts)
    assert world_bound((np.zeros(2), np.full(2, 300.0))) == 300.0
    assert world_bound((np.zeros(2), np.full(2, 10.0))) == 100.0


@pytest.mark.parametrize("field, value", [
    ("pieces", 0), ("pieces", -1), ("pieces", 2.5), ("degree", 0), ("gap", -1.0),
    ("gap", float("nan")), ("gap", 1.0), ("time_limit", 0.0), ("time_limit", -1.0),
    ("time_limit", 1e300),
    ("coefficient_bound", 0.0), ("multiplier_bound", -5.0), ("radius", -0.1),
    ("radius", float("inf")), ("cost_weight", 0.0), ("duration", 0.0), ("duration", "1"),
    ("warm_start_tries", -1), ("samples", 1), ("method", "milp"), ("disjunction", "or"),
    ("basis", "chebyshev"), ("pieces", True)])
def test_planner_options_name_a_bad_field(field, value):
    with pytest.raises(UAVError, match=field):
        PlannerOptions(**{field: value})


@pytest.mark.parametrize("start, goal, fragment", [
    ("here", [1, 1], "start and goal must be points"), ([1, 1], [1, 1, 1], "must be 1-, 2- or 3-D"),
    ([np.nan, 1], [1, 1], "must be finite"), ([1, 2, 3, 4], [1, 2, 3, 4], "1-, 2- or 3-D")])
def test_boundary_conditions_name_what_is_wrong(start, goal, fragment):
    with pytest.raises(UAVError, match=fragment):
        BoundaryConditions(start, goal)
    with pytest.raises(UAVError, match="start_velocity"):
        BoundaryConditions([1, 1], [2, 2], start_velocity="fast")
