"""Fig. 5-14's cut-off (lvis.cutoff) on synthetic costs whose cut-off is known, and the
wall-distance evaluation end to end on a tiny run (lvis.parametric, `lvis eval --wall-distance`)."""
import json

import numpy as np
import pytest

from contactmip.errors import InputError
from contactmip.lvis.cutoff import cutoff, fit_slope, learned_surface
from contactmip.lvis.nets import MLP, Conditioned
from contactmip.lvis.run import RunConfig, RunDir
from contactmip.lvis.sample import SampleConfig
from cli_runner import run_cli

V = np.linspace(-6, 6, 61)
D = np.linspace(0.5, 2.0, 61)
REF = 100.0 * V ** 2


@pytest.mark.parametrize("rule", ["inner", "outer"])
def test_a_step_at_the_line_is_found_within_a_grid_step(rule):
    a = 0.5
    J = REF[:, None] * (1 - 0.5 * (D[None, :] < a * np.abs(V)[:, None]))
    v, d = cutoff(V, D, J, REF, margin=0.1, min_velocity=1.0, rule=rule)
    assert v.min() >= 1.0 and v.max() <= 4.0  # only where the line crosses the range
    assert np.all(np.abs(d - a * v) <= D[1] - D[0] + 1e-12)
    assert fit_slope(v, d) == pytest.approx(a, rel=0.01)


def test_a_smooth_departure_gives_the_slope_of_its_margin_crossing():
    a, w, fine = 0.7, 0.02, np.linspace(0.5, 2.0, 601)
    s = 1 / (1 + np.exp(-(a * np.abs(V)[:, None] - fine[None, :]) / w))
    J = REF[:, None] * (1 + 0.4 * s)  # a rise above the reference this time
    v, d = cutoff(V, fine, J, REF, margin=0.1)
    shift = w * np.log(3)  # 0.4 s = 0.1 at s = 1/4, where a |v| - d = w ln(1/3)
    np.testing.assert_allclose(d, a * v + shift, atol=1e-3)
    assert fit_slope(v, d) == pytest.approx(a, rel=0.03)


def test_the_rules_differ_on_a_far_dip_only():
    """A dip below the reference at the far end (a net under-estimating there) moves the
    outer rule's point to it and leaves the inner rule's at the line."""
    a = 0.5
    J = REF[:, None] * (1 - 0.5 * (D[None, :] < a * np.abs(V)[:, None]))
    dip = (np.abs(V) >= 1.0) & (np.abs(V) <= 2.0)
    J[dip, -3:-1] *= 0.8  # off by 20 % at two far distances, back within at the last
    vi, di = cutoff(V, D, J, REF, margin=0.1, min_velocity=1.0)
    vo, do = cutoff(V, D, J, REF, margin=0.1, min_velocity=1.0, rule="outer")
    assert np.all(np.abs(di - a * vi) <= D[1] - D[0] + 1e-12)
    far = (vo >= 1.0) & (vo <= 2.0)
    assert np.all(do[far] > D[-4]) and fit_slope(vi, di) == pytest.approx(a, rel=0.01)
    with pytest.raises(InputError, match="rule"):
        cutoff(V, D, J, REF, rule="middle")


def test_no_departure_or_departure_everywhere_gives_no_points():
    v, d = cutoff(V, D, np.repeat(REF[:, None], D.size, 1), REF)
    assert v.size == 0 and np.isnan(fit_slope(v, d))
    v, _ = cutoff(V, D, np.repeat(2 * REF[:, None], D.size, 1), REF)
    assert v.size == 0


def test_bad_shapes_are_refused():
    with pytest.raises(InputError, match="shape"):
        cutoff(V, D, np.zeros((3, 3)), REF)
    with pytest.raises(InputError, match="ascending"):
        cutoff(V, D[::-1], np.zeros((V.size, D.size)), REF)


def test_the_surface_puts_the_velocity_and_the_distance_where_the_net_reads_them():
    from contactmip.contact import load_model
    cm = load_model("cartpole")
    net = lambda z: np.array([z[2] ** 2 + 10 * z[4] + z[0]])  # noqa: E731
    J = learned_surface(net, cm, "wall_distance", ("wall_distance",), {"wall_distance": 1.5},
                        V[:3], D[:2])
    np.testing.assert_allclose(J, V[:3, None] ** 2 + 10 * D[None, :2])


def test_conditioned_gradient_is_the_state_part():
    net = MLP(5).numpy()
    rng = np.random.default_rng(1)
    for W in net.W:
        W += rng.standard_normal(W.shape)
    f = Conditioned(net, (0.8,))
    x = np.array([0.1, -0.2, 1.5, 0.3])
    y, g = f.value_and_grad(x)
    assert y == pytest.approx(float(net(np.r_[x, 0.8])[0]))
    fd = [(f(x + 1e-6 * e)[0] - f(x - 1e-6 * e)[0]) / 2e-6 for e in np.eye(4)]
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("figures", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_eval_across_distances_end_to_end(tmp_path, capsys, figures):
    run = RunDir(tmp_path / "run", RunConfig(
        vary=("wall_distance",), sample=SampleConfig(time_limit=None,
                                                     params=(("limits/nodes", 10),))))
    run.save_state(run.new_state())
    out = tmp_path / "e"
    code, err = run_cli(["lvis", "eval", "--run", str(run.path), "--out", str(out), "--grid",
                         "1", "--seconds", "0.05", "--workers", "1", "--wall-distance", "0.4",
                         "1.0", "2.5", "--fig-samples", "2", "--fig-seed", "5",
                         *([] if figures else ["--no-figures"])], capsys)
    assert code == 0, err
    rep = json.loads((out / "eval.json").read_text())
    envs = rep["summary"]["environments"]
    assert [(e["value"], e["trained"]) for e in envs] == [(0.4, False), (1.0, True),
                                                           (2.5, False)]
    assert set(rep["runs_env"]) == {"wall_distance = 0.4", "wall_distance = 1", "wall_distance "
                                                                                 "= 2.5"}
    f = rep["summary"]["fig5_14"]
    assert f["fresh_seed"] == 5 and f["horizon"] == pytest.approx(0.5)
    assert f["fresh_samples"] <= 2
    if figures:
        for name in ("fig5_14", "stabilised", "grids"):
            assert (out / rep["figures"][name].split("/")[-1]).is_file()


def test_a_fixed_run_at_other_distances_keeps_its_state_only_nets(tmp_path, capsys):
    run = RunDir(tmp_path / "fixed", RunConfig())
    run.save_state(run.new_state())
    out = tmp_path / "e"
    code, err = run_cli(["lvis", "eval", "--run", str(run.path), "--out", str(out), "--grid",
                         "1", "--seconds", "0.05", "--workers", "1", "--wall-distance", "1.5",
                         "0.8", "--no-figures"], capsys)
    assert code == 0, err
    envs = json.loads((out / "eval.json").read_text())["summary"]["environments"]
    assert [(e["value"], e["trained"]) for e in envs] == [(1.5, True), (0.8, False)]
    assert "fig5_14" not in json.loads((out / "eval.json").read_text())["summary"]
