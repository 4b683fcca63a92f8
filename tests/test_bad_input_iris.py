"""`contactmip iris` on bad input: each row is refused with exit 2 and a message naming what to
fix, before any computation; a margin is never negative and a "verified" region is re-checked
here by linear programs of its own."""
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

import json_strategies
from cli_runner import expect_refusal, run_cli
from contactmip.geometry import GeometryError
from contactmip.geometry.worlds import World, WorldFileError

WORLD = {"lower": [0, 0], "upper": [10, 10],
         "obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]], [[1, 7], [3, 7], [2, 9]]],
         "seeds": [[1.0, 1.0]]}

ARGS = [  # (options, message fragment)
    (["--margin", "-1"], "--margin: -1 must be at least 0"),
    (["--margin", "nan"], "--margin: 'nan' is not a finite number"),
    (["--margin", "inf"], "not a finite number"),
    (["--margin", "abc"], "'abc' is not a number"),
    (["--regions", "0"], "--regions: 0 is outside [1, 50]"),
    (["--regions", "-3"], "--regions"),
    (["--regions", "1e9"], "is not an integer"),
    (["--grid", "0"], "--grid: 0 is outside"),
    (["--grid", "1000", "--world", "random3d"], "exceeds 1,000,000 points"),
    (["--obstacles", "-1"], "--obstacles: -1 is outside [0, 10000]"),
    (["--obstacles", "100000"], "--obstacles"),
    (["--seed", "-1"], "--seed: -1 must be at least 0"),
    (["--world", "random2D"], "neither one of random2d, random3d, wafr nor an existing file"),
]

FILES = [  # (file contents, message fragment)
    ("{oops", "cannot read world file"),
    ("", "cannot read world file"),
    ("[1, 2]", "must hold a JSON object"),
    ({"lower": [0, 0]}, "lacks the key 'upper'"),
    ({**WORLD, "lower": "ab"}, "lower must be a list of numbers"),
    ({**WORLD, "lower": ["a", "b"]}, "lower must be a list of numbers"),
    ({**WORLD, "lower": 3}, "lower must be a list of numbers"),
    ({**WORLD, "upper": [-1, 10]}, "upper must exceed lower"),
    ({**WORLD, "upper": [10, 10, 10]}, "lower has 2 entries, upper 3"),
    ({"lower": [], "upper": [], "obstacles": []}, "give one per axis"),
    ({**WORLD, "obstacles": "x"}, "obstacles must be a list"),
    ({**WORLD, "obstacles": [[[1, 1], [2, 2, 2], [1, 2]]]}, "obstacle 0 must be"),
    ({**WORLD, "obstacles": [{"a": 1}]}, "obstacle 0 must be"),
    ({**WORLD, "obstacles": [[]]}, "obstacle 0 must be"),
    ({**WORLD, "obstacles": [[[1, 1], [2, 2], [3, 3]]]}, "obstacle 0 is flat"),
    ({**WORLD, "obstacles": [[[1, 1, 1], [2, 2, 2], [1, 2, 1], [2, 1, 2]]]}, "dimension 3, not 2"),
    ({**WORLD, "obstacles": [[[1, 1], [2, "nan"], [1, 2]]]}, "NaN or infinite"),
    ({**WORLD, "seeds": "here"}, "seeds must be"),
    ({**WORLD, "seeds": [1, 1]}, "seeds must be"),
    ({**WORLD, "seeds": [[1, 1, 1]]}, "seeds have dimension 3"),
    ({**WORLD, "seeds": [[20, 20]]}, "outside the bounds"),
    ({**WORLD, "seeds": [[5, 5]]}, "lies in (or within margin"),
]


@pytest.mark.parametrize("options, fragment", ARGS, ids=[" ".join(a) for a, _ in ARGS])
def test_bad_option_is_refused(options, fragment, tmp_path, capsys):
    expect_refusal(["iris", *options, "--out", tmp_path], fragment, capsys)
    assert not (tmp_path / "regions.json").exists()


@pytest.mark.parametrize("contents, fragment", FILES, ids=[f for _, f in FILES])
def test_bad_world_file_is_refused(contents, fragment, tmp_path, capsys):
    path = tmp_path / "world.json"
    path.write_text(contents if isinstance(contents, str) else json.dumps(contents))
    expect_refusal(["iris", "--world", path, "--regions", "2", "--grid", "5", "--out",
                    tmp_path / "out"], fragment, capsys)


def test_paths_that_are_not_files_or_writable_folders(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    expect_refusal(["iris", "--world", tmp_path], "Is a directory", capsys)
    expect_refusal(["iris", "--world", tmp_path / "missing.json"], "nor an existing file", capsys)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\x00\xff\xfe")
    expect_refusal(["iris", "--world", binary], "cannot read world file", capsys)
    # an unwritable --out is refused before the regions are grown
    expect_refusal(["iris", "--out", blocker / "sub"], "is not writable", capsys)


@pytest.mark.parametrize("dim", [1, 4])
def test_worlds_without_a_figure_still_write_their_regions(dim, tmp_path, capsys):
    world = {"lower": [0] * dim, "upper": [10] * dim, "seeds": [[1] * dim],
             "obstacles": [np.r_[np.full((1, dim), 4.0), 4.0 + 2 * np.eye(dim)].tolist()]}
    path = tmp_path / "world.json"
    path.write_text(json.dumps(world))
    code, text = run_cli(["iris", "--world", path, "--regions", "1", "--grid", "3", "--out",
                          tmp_path], capsys)
    assert code == 0 and "Traceback" not in text, text
    assert f"no figure for a {dim}-D world" in text
    assert len(json.loads((tmp_path / "regions.json").read_text())["regions"]) == 1


def depth_and_distance(A, b, centre, V):
    """Independent checks of a 2-D obstacle (vertices V) against the region {A x <= b} (with an
    interior point ``centre``): the deepest point of the obstacle's hull inside the region (max t
    with A v + t <= b, an LP; <= 0 when none is inside) and their distance, as the widest
    separating slab over the directions that can attain it (face normals of either polygon and
    vertex-to-vertex directions): exact for two disjoint convex polygons."""
    k = len(V)
    res = linprog(np.r_[np.zeros(k), -1], A_ub=np.hstack([A @ V.T, np.ones((len(b), 1))]),
                  b_ub=b, A_eq=np.r_[np.ones(k), 0][None], b_eq=[1],
                  bounds=[(0, None)] * k + [(None, None)], method="highs")
    R = HalfspaceIntersection(np.c_[A, -b], centre).intersections
    H = V[ConvexHull(V).vertices]
    edges = np.roll(H, -1, axis=0) - H
    dirs = np.vstack([A, np.c_[edges[:, 1], -edges[:, 0]], (V[:, None] - R[None]).reshape(-1, 2)])
    dirs = dirs[np.linalg.norm(dirs, axis=1) > 1e-12]
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    gaps = np.concatenate([(V @ dirs.T).min(0) - (R @ dirs.T).max(0),
                           (R @ dirs.T).min(0) - (V @ dirs.T).max(0)])
    return -res.fun, float(gaps.max())


@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(margin=st.floats(min_value=-10, max_value=10, allow_nan=False))
def test_any_finite_margin_errs_cleanly_or_verifies_honestly(margin, tmp_path, capsys):
    path = tmp_path / "world.json"
    path.write_text(json.dumps(WORLD))
    out = tmp_path / f"out{margin!r}"
    code, text = run_cli(["iris", "--world", path, "--regions", "1", "--grid", "4",
                          "--margin", repr(margin), "--out", out], capsys)
    assert "Traceback" not in text
    if margin < 0:
        assert code == 2 and "--margin" in text
        return
    if code == 2:                                # the seed is too close for this clearance
        assert "within margin" in text, text
        return
    assert code == 0 and "verified" in text, text
    for reg in json.loads((out / "regions.json").read_text())["regions"]:
        A, b, centre = np.array(reg["A"]), np.array(reg["b"]), np.array(reg["ellipsoid"]["d"])
        for V in map(np.array, WORLD["obstacles"]):
            depth, clearance = depth_and_distance(A, b, centre, V)
            assert depth <= 1e-7
            assert clearance >= margin - 1e-6


json_values = json_strategies.json_values(4, 4)


@settings(max_examples=200, deadline=None)
@given(lower=json_values, upper=json_values, obstacles=json_values, seeds=json_values)
def test_any_json_world_is_a_world_or_a_typed_error(lower, upper, obstacles, seeds):
    try:
        world = World.from_json({"lower": lower, "upper": upper, "obstacles": obstacles,
                                 "seeds": seeds})
    except GeometryError as err:               # WorldFileError and the geometry's own checks
        assert str(err)
        return
    assert np.all(world.upper > world.lower)
    assert all(V.shape[1] == world.dim for V in world.obstacles)
    assert not isinstance(world, WorldFileError)
