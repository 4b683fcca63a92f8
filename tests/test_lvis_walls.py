"""The cart-pole with the wall distance as an environment parameter (thesis 5.5): the moved
model against a model file written with the walls there, samples at several distances, nets of
[x, d], DAgger's per-rollout distance through a kill and resume, and old datasets."""
import json
import warnings

import numpy as np
import pytest

from contactmip.contact import ParameterError, load_model, params
from contactmip.contact.spec import build, model_path, read
from contactmip.lvis.collect import LocalPool, model_by_name
from contactmip.lvis.dagger import DaggerConfig, draw_env, iteration_tasks
from contactmip.lvis.dataset import Dataset, training_arrays
from contactmip.lvis.nets import TrainConfig
from contactmip.lvis.run import RunConfig, RunDir, train
from contactmip.lvis.sample import Sample, SampleConfig, env_value, make_sample
from run_kill import kill_after_first_shard

LCS_FIELDS = ("Ex", "Fx", "Fu", "Fw", "e0", "Yx", "Yw", "y0", "w_max")
STATES = [np.array(x) for x in ([0.0, 0.0, 0.0, 0.0], [0.3, 0.4, 2.0, -1.0],
                                [-0.2, -0.6, -3.0, 2.0], [0.45, 0.9, 0.0, 0.0])]


def walls_file(d: float):
    """The cart-pole model file with its walls written at -+d by hand."""
    path = model_path("cartpole")
    data = read(path)
    data["surfaces"]["left_wall"]["point"] = [-d, 0.0]
    data["surfaces"]["right_wall"]["point"] = [d, 0.0]
    return build(data, path)


@pytest.mark.parametrize("d", [1.5, 0.5, 0.8, 2.5])
def test_the_moved_model_has_the_lcs_of_a_file_with_the_walls_there(d):
    base = load_model("cartpole")
    moved, ref = params.at(base, wall_distance=d), walls_file(d)
    assert params.values(moved) == {"wall_distance": pytest.approx(d)}
    assert params.values(base) == {"wall_distance": 1.5}  # the base model is not changed
    for x in STATES:
        if (ref.gaps(x) < 0).any():
            continue
        a, b = moved.lcs(x), ref.lcs(x)
        for f in LCS_FIELDS:
            np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-12,
                                       err_msg=f"{f} at d={d}, x={x}")
        np.testing.assert_allclose(moved.gaps(x), ref.gaps(x), atol=1e-12)
    if d == 1.5:  # the nominal distance: exactly the shipped model
        for f in LCS_FIELDS:
            assert np.array_equal(getattr(moved.lcs(STATES[1]), f),
                                  getattr(base.lcs(STATES[1]), f))


def test_the_declaration_reads_from_the_model_file():
    p = load_model("cartpole").parameters["wall_distance"]
    assert (p.surfaces, p.low, p.high, p.nominal) == (("left_wall", "right_wall"), 0.5, 2.0, 1.5)
    assert load_model("pendubot").parameters == {}


@pytest.mark.parametrize("d", [0.5, 1.1, 2.0])
def test_samples_at_several_distances_pass_both_checks(d):
    """make_sample raises SampleCheckError unless both checks pass; the sample also records d,
    and its walls (n . p) sit at -d."""
    cm, L = model_by_name("cartpole", (("wall_distance", d),))
    cfg = SampleConfig(time_limit=None, params=(("limits/nodes", 30),))
    for x0 in ([0.0, 0.0, 3.0, 0.0], [0.1, 0.2, -2.0, 1.0]):
        s = make_sample(cm, np.array(x0), cfg, L, key="t")
        assert s.J_lb <= s.J_ub + 1e-6 * abs(s.J_ub)
        assert abs(s.resim_cost - s.J_ub) <= 1e-3 + 1e-3 * abs(s.J_ub)
        assert (s.env_names, s.env) == (["wall_distance"], [pytest.approx(d)])
        assert s.walls == [pytest.approx(-d)] * 2


def test_nets_take_the_state_and_the_distance(tmp_path):
    cfg = RunConfig(vary=("wall_distance",))
    run = RunDir(tmp_path / "r", cfg)
    st = run.new_state()
    assert {k: t.net.n_in for k, t in st["trainers"].items()} == {"cost": 5, "policy": 5}
    assert RunDir(tmp_path / "fixed", RunConfig()).new_state()["trainers"]["cost"].net.n_in == 4
    s = [_sample(f"k{i}", env=[0.5 + 0.1 * i]) for i in range(3)] + [_sample("old", env=None)]
    X, T, U, val = training_arrays(s, mirror=True, env=cfg.env_defaults())
    assert X.shape == (8, 5)
    np.testing.assert_allclose(X[:4, 4], [0.5, 0.6, 0.7, 1.5])  # "old" has no d: the nominal
    np.testing.assert_allclose(X[4:, 4], X[:4, 4])  # the mirror image keeps d
    np.testing.assert_allclose(X[4:, :4], -X[:4, :4])


def _sample(key, env):
    extra = {} if env is None else {"env_names": ["wall_distance"], "env": env}
    return Sample(key=key, x0=[0.1, 0.2, 1.0, 0.0], u=[1.0], J_lb=1.0, J_ub=2.0, gap=0.5,
                  status="time_limit", solve_time=0.1, nodes=1, backend="scip",
                  warm_start="lqr", ws_lqr=3.0, ws_learned=float("inf"), resim_cost=2.0,
                  model="cartpole", dt=0.025, N=20, Q=[10.0, 100.0, 1.0, 10.0], R=[0.1],
                  walls=[-1.5, -1.5], mu=[0.5, 0.5], **extra)


def test_a_dataset_without_the_env_columns_still_loads(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    row = _sample("old-s000", None).row()
    del row["env_names"], row["env"]
    (tmp_path / "d").mkdir()
    pq.write_table(pa.Table.from_pylist([row]), tmp_path / "d" / "old.parquet")
    ds = Dataset(tmp_path / "d")
    ds.append("new", [_sample("new-s000", [0.7])])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = {s.key: s for s in ds.samples()}
    assert got["old-s000"].env == [] and env_value(got["old-s000"], "wall_distance", 1.5) == 1.5
    assert env_value(got["new-s000"], "wall_distance", 1.5) == 0.7


def test_rollout_distances_are_seeded_uniform_and_leave_the_initial_states_alone():
    cm = load_model("cartpole")
    d = [draw_env(cm, ("wall_distance",), 3, it, r)[0][1] for it in range(40) for r in range(3)]
    assert min(d) >= 0.5 and max(d) <= 2.0 and np.std(d) > 0.3
    assert d[:3] == [draw_env(cm, ("wall_distance",), 3, 0, r)[0][1] for r in range(3)]
    from contactmip.lvis.nets import MLP
    net = MLP(5).numpy()
    varied = iteration_tasks(0, 3, net, SampleConfig(), DaggerConfig(), vary=("wall_distance",))
    fixed = iteration_tasks(0, 3, MLP(4).numpy(), SampleConfig(), DaggerConfig())
    for a, b in zip(varied, fixed):
        assert a.env[0][0] == "wall_distance" and b.env == ()
        if all(model_by_name("cartpole", a.env)[0].gaps(np.array(b.x0)) >= 0):
            assert a.x0 == b.x0  # same draw unless it had to be redrawn inside the walls


CONFIG = """
from contactmip.lvis.dagger import DaggerConfig
from contactmip.lvis.nets import TrainConfig
from contactmip.lvis.run import RunConfig
from contactmip.lvis.sample import SampleConfig
cfg = RunConfig(seed=11, sample=SampleConfig(time_limit=2.0, params=(("limits/nodes", 20),)),
                dagger=DaggerConfig(rollouts=3, steps=3), train=TrainConfig(epochs=1, batch_size=8),
                vary=("wall_distance",))
"""


def test_a_killed_varying_run_resumes_with_each_rollouts_distance(tmp_path):
    path = tmp_path / "run"
    before = kill_after_first_shard(path, CONFIG, cap=600)
    assert 1 <= len(before) < 3, "the kill should land inside iteration 0"
    ns = {}
    exec(CONFIG, ns)
    run = RunDir(path, ns["cfg"])
    assert json.loads((path / "config.json").read_text())["vary"] == ["wall_distance"]
    train(run, 10.0, LocalPool(1), progress=False, iterations=1)
    for name, raw in before.items():
        assert (path / "data" / name).read_bytes() == raw
    cm = load_model("cartpole")
    samples = run.dataset.samples()
    assert run.dataset.tasks() == {"it0000-r00", "it0000-r01", "it0000-r02"}
    for r in range(3):
        want = draw_env(cm, ("wall_distance",), 11, 0, r)[0][1]
        got = {s.env[0] for s in samples if s.key.startswith(f"it0000-r{r:02d}")}
        assert got == {want}
    assert run.nets()["cost"].W[0].shape == (24, 5)


@pytest.mark.parametrize("make, fragment", [
    (lambda cm: params.at(cm, wall_distance=0.0), "wall_distance must be a finite number > 0"),
    (lambda cm: params.at(cm, wall_distance=-1.0), "must be a finite number > 0, not -1.0"),
    (lambda cm: params.at(cm, wall_distance=float("nan")), "not nan"),
    (lambda cm: params.at(cm, wall_distance=True), "not True"),
    (lambda cm: params.at(cm, wall_height=1.0), "has no environment parameter 'wall_height' "
                                                 "(its parameters: wall_distance)"),
    (lambda cm: params.at(load_model("pendubot"), wall_distance=1.0),
     "pendubot has no environment parameter 'wall_distance' (its parameters: none)"),
    (lambda cm: RunConfig(vary=("wall_height",)), "no environment parameter 'wall_height'"),
    (lambda cm: RunConfig(vary=("wall_distance", "wall_distance")), "once"),
    (lambda cm: RunConfig(model="pendubot", vary=("wall_distance",)), "pendubot has no"),
])
def test_bad_parameters_are_refused(make, fragment):
    with pytest.raises(ParameterError if "once" not in fragment else ValueError) as err:
        make(load_model("cartpole"))
    assert fragment in str(err.value)


@pytest.mark.parametrize("table, fragment", [
    ({"surfaces": ["left_wall", "floor"], "range": [0.5, 2.0]}, "'floor' is not one of the "
                                                                "surfaces"),
    ({"surfaces": [], "range": [0.5, 2.0]}, "must be a non-empty list of surface names"),
    ({"surfaces": ["left_wall"], "range": [2.0, 0.5]}, "0 < low < high"),
    ({"surfaces": ["left_wall"], "range": [0.0, 0.5]}, "0 < low < high"),
    ({"surfaces": ["left_wall"], "range": [0.5]}, "must be a list of 2 numbers"),
    ({"surfaces": ["left_wall"], "range": [0.5, 2.0], "step": 1}, "unknown key"),
    ({"range": [0.5, 2.0]}, "surfaces: is required"),
])
def test_bad_parameter_tables_name_their_field(table, fragment):
    from contactmip.contact import ModelFileError
    path = model_path("cartpole")
    data = read(path)
    data["parameters"] = {"wall_distance": table}
    with pytest.raises(ModelFileError) as err:
        build(data, path)
    assert "parameters.wall_distance" in str(err.value) and fragment in str(err.value)


def test_surfaces_at_different_distances_are_refused():
    from contactmip.contact import ModelFileError
    path = model_path("cartpole")
    data = read(path)
    data["surfaces"]["right_wall"]["point"] = [1.2, 0.0]
    with pytest.raises(ModelFileError, match="must all lie at one distance > 0"):
        build(data, path)


def test_eval_keeps_the_cutoff_summary_when_a_figure_fails(tmp_path, monkeypatch):
    """The grid and Fig. 5-14's cut-off are in eval.json before the figures are drawn."""
    import contactmip.viz.walls as walls_viz
    from contactmip.app.cli import main

    def broken(*a, **k):
        raise RuntimeError("a figure failed")

    monkeypatch.setattr(walls_viz, "env_figures", broken)
    with pytest.raises(RuntimeError, match="a figure failed"):
        main(["lvis", "eval", "--run", "cartpole-walls", "--grid", "1", "--wall-distance", "1.0",
              "--workers", "1", "--fig-samples", "1", "--fig-seed", "3", "--out",
              str(tmp_path / "e")])
    summary = json.loads((tmp_path / "e" / "eval.json").read_text())["summary"]
    assert summary["environments"][0]["value"] == 1.0
    assert summary["fig5_14"]["fresh_samples"] <= 1 and summary["fig5_14"]["slope"] > 0
