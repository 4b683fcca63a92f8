"""The evaluation grid and stabilised rule each model file declares ([evaluation], thesis 5.4.1 and
5.4.2), the humanoid's evaluation with the controllers that need no trained net on both engines,
its capture-region counts and the animated run."""
import json
import shutil

import numpy as np
import pytest
from PIL import Image

from contactmip.contact import ModelFileError
from contactmip.contact.spec import evaluation, models_dir
from contactmip.errors import InputError
from contactmip.lvis.collect import model_by_name
from contactmip.lvis.evaluate import (EvalTask, check_cells, episode, evaluate_model, grid_axes,
                                      grid_states, make_controller, recovery_state, stabilised)
from contactmip.lvis.figure_data import capture_counts, capture_overlay


def test_cartpole_grid_is_the_thesis_grid():
    """Cart velocity linspace(-8, 8, 11) x pole velocity linspace(-pi, pi, 11), row-major, the
    rest zero: the grid the shipped cart-pole evaluation was made on."""
    X = grid_states("cartpole")
    cv, pv = np.linspace(-8, 8, 11), np.linspace(-np.pi, np.pi, 11)
    want = np.array([[0.0, 0.0, a, b] for a in cv for b in pv])
    assert np.array_equal(X, want)
    assert grid_states("cartpole", 3).shape == (9, 4)
    assert np.array_equal(grid_states(model_by_name("cartpole")[0]), X)  # by the model's name


def test_humanoid_grid_is_the_nominal_posture_pushed_on_two_velocities():
    cm, _ = model_by_name("humanoid")
    X = grid_states("humanoid")
    names = cm.state_names
    iy, it = names.index("v[base_y]"), names.index("v[base_theta]")
    assert X.shape == (225, 22)
    for k, x in enumerate(X):
        i, j = divmod(k, 15)
        assert x[iy] == np.linspace(-1.5, 1.5, 15)[i]
        assert x[it] == np.linspace(-np.pi, np.pi, 15)[j]
        rest = np.delete(x - cm.x_star, [iy, it])
        assert not rest.any()
    ax = grid_axes("humanoid")
    assert ax.names == ("v[base_y]", "v[base_theta]") and ax.units == ("m/s", "rad/s")
    assert ax.shape == (15, 15) and grid_axes("humanoid", 4).shape == (4, 4)


def test_pendubot_declares_no_evaluation():
    with pytest.raises(ModelFileError, match=r"evaluation: the model file declares no "
                                             r"\[evaluation\] table"):
        grid_states("pendubot")


def _cartpole_run(cost=50.0, theta=0.0, thetadot=0.0, x=3.0, failed=""):
    return cost, np.array([x, theta, -2.0, thetadot]), failed


@pytest.mark.parametrize("run, expected", [
    (_cartpole_run(), True),
    (_cartpole_run(cost=99.999), True),
    (_cartpole_run(cost=100.0), False),  # strictly below the threshold
    (_cartpole_run(theta=0.1), True),
    (_cartpole_run(theta=-0.1 - 1e-9), False),
    (_cartpole_run(thetadot=0.5), True),
    (_cartpole_run(thetadot=0.51), False),
    (_cartpole_run(x=-1.4), True),  # the cart's position and velocity are not judged
    (_cartpole_run(failed="plant at tick 3: ..."), False),
])
def test_cartpole_stabilised_rule(run, expected):
    assert stabilised(*run, "cartpole") is expected


def _humanoid_final(offsets):
    cm, _ = model_by_name("humanoid")
    x = cm.x_star.copy()
    for name, v in offsets.items():
        x[cm.state_names.index(name)] += v
    return x


@pytest.mark.parametrize("cost, offsets, failed, expected", [
    (0.0, {}, "", True),
    (499.0, {"q[base_theta]": 0.1, "q[base_z]": -0.099, "v[base_y]": 0.5}, "", True),
    (500.0, {}, "", False),
    (10.0, {"q[base_theta]": 0.11}, "", False),  # leaning
    (10.0, {"q[base_z]": -0.15}, "", False),  # crouched or fallen to its knees
    (10.0, {"v[base_y]": -0.6}, "", False),  # still moving
    (10.0, {"v[base_theta]": 0.6}, "", False),
    (10.0, {"v[base_z]": 0.6}, "", False),
    (10.0, {"q[base_y]": 0.7, "q[l_arm_rotation]": 1.0}, "", True),  # stepped, reached
    (10.0, {}, "controller at tick 7: ...", False),
])
def test_humanoid_stabilised_rule(cost, offsets, failed, expected):
    assert stabilised(cost, _humanoid_final(offsets), failed, "humanoid") is expected


CENTRE, EDGE, CORNER = 112, 7 * 15 + 9, 224  # rest; 0 m/s, +0.9 rad/s; +1.5 m/s, +pi rad/s


@pytest.mark.parametrize("engine", ["lcp", "mujoco"])
def test_humanoid_lqr_cells_run_on_both_engines(engine):
    """Three cells of the grid, 4 s each: finite runs to the end (or a stated failure), each
    record's verdict the rule's on its own numbers; rest stays standing, the corner falls."""
    X = grid_states("humanoid")
    cells = (CENTRE, EDGE, CORNER)
    runs = EvalTask("t", "LQR", {}, tuple(tuple(X[i]) for i in cells), cells, 4.0, "humanoid",
                    engine).run()
    for r in runs:
        assert np.isfinite(r["cost"]) and np.isfinite(r["final"]).all()
        assert r["ticks"] == 400 or r["failed"]
        assert r["stabilised"] == stabilised(r["cost"], r["final"], r["failed"], "humanoid")
        assert r["latency_ms_p50"] is not None and r["cpu_s"] > 0
    centre, _, corner = runs
    assert centre["stabilised"] and centre["cost"] < 0.01  # the input cost of holding its weight
    assert not corner["stabilised"] and corner["cost"] > 500


@pytest.mark.slow  # a tick takes 0.2 s to seconds on a loaded machine
def test_mpc_lqr_runs_a_humanoid_cell_with_a_tick_time_limit():
    """MPC + LQR (the one-step MIQP with the LQR terminal cost) under a per-tick limit: every
    tick answers (a re-checked incumbent) or the run states which tick failed."""
    X = grid_states("humanoid")
    r, = EvalTask("t", "MPC + LQR", {}, (tuple(X[EDGE]),), (EDGE,), 0.05, "humanoid", "lcp",
                  onestep_time_limit=0.2).run()
    assert np.isfinite(r["cost"]) and np.isfinite(r["final"]).all()
    assert r["ticks"] == 5 or r["failed"].startswith("controller at tick")


def test_a_state_past_a_joint_limit_ends_the_run_as_a_controller_failure():
    """The one-step MIQP refuses a state the plant pushed further past a joint limit than its
    controller reads as at the limit (1 cm; MuJoCo's soft limits allow it): the run fails with
    the reason, the evaluation goes on."""
    cm, L = model_by_name("humanoid")
    x0 = cm.x_star.copy()
    x0[cm.state_names.index("q[l_leg_extension]")] = 0.4614  # limit 0.475
    cost, x, ticks, failed, _ = episode(cm, make_controller("MPC + LQR", cm, L, {}, 0.2), x0,
                                        0.05)
    assert ticks == 0 and failed.startswith("controller at tick 0: ")
    assert "q[l_leg_extension] = 0.4614 outside [0.475, 0.95]" in failed
    assert not stabilised(cost, x, failed, "humanoid")


def test_cells_are_checked():
    assert check_cells(None, 9) is None and check_cells([3, 1, 3], 9) == (1, 3)
    for bad in ([9], [-1], [1.5], [True], []):
        with pytest.raises(InputError):
            check_cells(bad, 9)


def test_capture_counts_are_the_region_and_verdicts_cell_by_cell():
    cm, _ = model_by_name("humanoid")
    ax = grid_axes("humanoid")
    rng = np.random.default_rng(3)
    runs = [{"index": i, "stabilised": bool(rng.random() < 0.4), "cost": 1.0}
            for i in range(ax.size)]
    partial = runs[::7]
    grids = {"lcp": {"LQR": runs, "MPC + LQR": partial}}
    overlay = capture_overlay(cm, ax, grids)
    assert set(overlay.stabilised) == {"LQR, LCP simulator"}  # a partial grid is not drawn
    counts = capture_counts(overlay, grids)
    region = overlay.region.reshape(-1)
    assert counts["fraction"] == pytest.approx(region.mean()) and counts["of"] == 225
    assert counts["fraction"] == pytest.approx(0.23, abs=0.03)  # the original's about 23 %
    for name, rs in grids["lcp"].items():
        c = counts["engines"]["lcp"][name]
        inside = sum(1 for r in rs if r["stabilised"] and region[r["index"]])
        outside = sum(1 for r in rs if r["stabilised"] and not region[r["index"]])
        assert (c["stabilised_inside"], c["stabilised_outside"]) == (inside, outside)
        assert c["runs"] == len(rs)
    assert capture_overlay(model_by_name("cartpole")[0], grid_axes("cartpole"), {}) is None


def test_eval_without_a_run_writes_both_engines_grids(tmp_path, capsys):
    """`lvis eval --model humanoid --controllers lqr --engine both` on a 2 x 2 grid: both
    engines' runs and the capture counts beside them."""
    from contactmip.app.cli import main
    assert main(["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--engine",
                 "both", "--grid", "2", "--seconds", "0.3", "--workers", "1", "--no-figures",
                 "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    report = json.loads((tmp_path / "eval.json").read_text())
    assert report["summary"] == summary and summary["grid"] == [2, 2]
    assert [r["index"] for r in report["runs"]["LQR"]] == [0, 1, 2, 3]
    assert [r["index"] for r in report["runs_mujoco"]["LQR"]] == [0, 1, 2, 3]
    assert set(summary["capture"]["engines"]) == {"lcp", "mujoco"}
    assert summary["engines"]["mujoco"]["controllers"]["LQR"]["runs"] == 4


def test_the_figures_of_a_humanoid_evaluation(tmp_path):
    """The grid and capture figures, and a GIF of the LQR from the model file's push with one
    frame per 0.04 s of its 1.5 s."""
    from contactmip.viz.lvis import all_figures
    done = evaluate_model("humanoid", tmp_path, ["LQR"], grid=2, workers=1, seconds=0.1)
    paths = all_figures(done.figures, tmp_path)
    assert set(paths) == {"fig5_10", "fig5_11", "fig5_12"}
    gif = Image.open(paths["fig5_10"])
    assert gif.format == "GIF" and gif.n_frames == len(range(0, 151, 4))
    cm, _ = model_by_name("humanoid")
    x0 = done.figures.recovery.x[0]
    assert x0[cm.state_names.index("v[base_y]")] == 0.5 and np.array_equal(
        x0, recovery_state("humanoid"))
    for key in ("fig5_11", "fig5_12"):
        assert open(paths[key], "rb").read(4) == b"\x89PNG"


def test_eval_of_some_cells_leaves_the_rest_out(tmp_path):
    done = evaluate_model("humanoid", tmp_path, ["LQR"], grid=3, workers=1, seconds=0.1,
                          figures=False, cells=[8, 0])
    runs = done.report["runs"]["LQR"]
    assert [r["index"] for r in runs] == [0, 8] and done.report["summary"]["cells"] == 2
    assert done.figures is None


def _model_file(tmp_path, table: str):
    """The pendubot's model file with ``table`` appended, beside a copy of its URDF."""
    src = models_dir() / "pendubot.toml"
    (tmp_path / "urdf").mkdir(exist_ok=True)
    shutil.copy(models_dir().parent / "urdf" / "pendubot.urdf", tmp_path / "urdf")
    (tmp_path / "m").mkdir(exist_ok=True)
    path = tmp_path / "m" / "p.toml"
    path.write_text(src.read_text() + "\n" + table)
    return path


AXES = """
[[evaluation.axes]]
velocity = "shoulder"
range = [-1.0, 1.0]
count = 5

[[evaluation.axes]]
velocity = "elbow"
range = [-2.0, 2.0]
count = 3
"""


def test_a_model_file_with_an_evaluation_table(tmp_path):
    path = _model_file(tmp_path, '[evaluation]\nmax_cost = 50.0\nfinal = { "q[shoulder]" = 0.2 }'
                                 '\nrecovery = { "v[elbow]" = 1.5 }\n' + AXES)
    e = evaluation(path)
    assert e.max_cost == 50.0 and e.final == (("q[shoulder]", 0.2),)
    assert [(a.joint, a.lo, a.hi, a.count) for a in e.axes] == [("shoulder", -1.0, 1.0, 5),
                                                                 ("elbow", -2.0, 2.0, 3)]
    assert grid_states(str(path)).shape == (15, 4)
    assert recovery_state(str(path)).tolist() == [0.0, 0.0, 0.0, 1.5]


@pytest.mark.parametrize("table, field, fragment", [
    ("[evaluation]\nmax_cost = 50.0\n", "evaluation.axes", "is required"),
    ("[evaluation]\nmax_cost = 0.0\n" + AXES, "evaluation.max_cost", "must be > 0"),
    ("[evaluation]\nmax_cost = 5.0\nwhat = 1\n" + AXES, "evaluation.what", "unknown key"),
    ("[evaluation]\nmax_cost = 5.0\n" + AXES.replace('"elbow"', '"knee"'),
     "evaluation.axes[1].velocity", "must be one of shoulder, elbow, not 'knee'"),
    ("[evaluation]\nmax_cost = 5.0\n" + AXES.replace('"elbow"', '"shoulder"'),
     "evaluation.axes", "both axes set the velocity of 'shoulder'"),
    ("[evaluation]\nmax_cost = 5.0\n" + AXES.replace("[-2.0, 2.0]", "[2.0, -2.0]"),
     "evaluation.axes[1].range", "low < high"),
    ("[evaluation]\nmax_cost = 5.0\n" + AXES.replace("count = 3", "count = 0"),
     "evaluation.axes[1].count", "integer >= 1"),
    ("[evaluation]\nmax_cost = 5.0\n" + AXES.split("[[evaluation.axes]]")[0]
     + "[[evaluation.axes]]" + AXES.split("[[evaluation.axes]]")[1],
     "evaluation.axes", "must be two"),
    ('[evaluation]\nmax_cost = 5.0\nfinal = { "q[knee]" = 0.1 }\n' + AXES,
     "evaluation.final.q[knee]", "is not a state coordinate"),
    ('[evaluation]\nmax_cost = 5.0\nfinal = { "v[elbow]" = 0.0 }\n' + AXES,
     "evaluation.final.v[elbow]", "must be > 0"),
    ('[evaluation]\nmax_cost = 5.0\nrecovery = { "q[elbow]" = 1.0 }\n' + AXES,
     "evaluation.recovery.q[elbow]", "is not a velocity coordinate"),
])
def test_a_bad_evaluation_table_names_its_field(tmp_path, table, field, fragment):
    path = _model_file(tmp_path, table)
    with pytest.raises(ModelFileError) as err:
        evaluation(path)
    assert err.value.field == field and fragment in str(err.value)
