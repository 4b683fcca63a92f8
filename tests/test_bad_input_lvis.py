"""Bad input to `contactmip lvis train | fit | eval | sample` and the LVIS configurations: a typed
error naming what to fix, exit 2, before any sample is solved or any net trained."""
import subprocess
import sys

import pytest

from contactmip.errors import InputError
from contactmip.lvis.dagger import DaggerConfig
from contactmip.lvis.nets import TrainConfig
from contactmip.lvis.run import RunConfig, RunDir
from contactmip.lvis.sample import Sample, SampleConfig
from cli_runner import run_cli



def _sample(key):
    return Sample(key=key, x0=[0.0, 0.1, 0.0, 0.0], u=[1.0], J_lb=1.0, J_ub=2.0, gap=0.5,
                  status="time_limit", solve_time=0.1, nodes=1, backend="scip", warm_start="lqr",
                  ws_lqr=3.0, ws_learned=float("inf"), resim_cost=2.0, model="cartpole",
                  dt=0.025, N=20, Q=[10.0, 100.0, 1.0, 10.0], R=[0.1], walls=[-1.5, -1.5],
                  mu=[0.5, 0.5])


@pytest.fixture(scope="module")
def places(tmp_path_factory):
    """Folders a user might point the commands at, by name (no row changes them)."""
    tmp_path = tmp_path_factory.mktemp("places")
    p = {"tmp": tmp_path, "file": tmp_path / "a_file", "full": tmp_path / "full",
         "empty_run": tmp_path / "empty_run", "other_run": tmp_path / "other_run",
         "bad_config": tmp_path / "bad_config", "bad_ckpt": tmp_path / "bad_ckpt",
         "trained": tmp_path / "trained", "pendubot": tmp_path / "pendubot"}
    p["file"].write_text("not a folder")
    p["full"].mkdir()
    (p["full"] / "notes.txt").write_text("my files")
    RunDir(p["empty_run"], RunConfig())
    RunDir(p["other_run"], RunConfig(seed=5))
    RunDir(p["bad_config"], RunConfig())
    (p["bad_config"] / "config.json").write_text('{"model": "cartpole", "seed": ')
    run = RunDir(p["bad_ckpt"], RunConfig())
    run.dataset.append("t", [_sample("t-s000")])
    run.checkpoint_path.write_bytes(b"PK\x03\x04 torn")
    run = RunDir(p["trained"], RunConfig())
    run.save_state(run.new_state())
    run = RunDir(p["pendubot"], RunConfig(model="pendubot"))
    run.save_state(run.new_state())
    return p


TRAIN = ["lvis", "train", "--minutes", "1", "--out", "{tmp}/run"]
CLI = [
    # lvis train
    (["lvis", "train", "--out", "{tmp}/run"], "the following arguments are required: --minutes"),
    ([*TRAIN, "--minutes", "-1"], "--minutes: -1 must be greater than 0"),
    ([*TRAIN, "--minutes", "0"], "--minutes: 0 must be greater than 0"),
    ([*TRAIN, "--minutes", "nan"], "--minutes: 'nan' is not a finite number"),
    ([*TRAIN, "--minutes", "soon"], "--minutes: 'soon' is not a number"),
    ([*TRAIN, "--epochs", "-1"], "--epochs: -1 must be at least 1"),
    ([*TRAIN, "--epochs", "0"], "--epochs: 0 must be at least 1"),
    ([*TRAIN, "--batch-size", "0"], "--batch-size: 0 must be at least 1"),
    ([*TRAIN, "--workers", "0"], "--workers: 0 must be at least 1"),
    ([*TRAIN, "--workers", "-2"], "--workers: -2 must be at least 1"),
    ([*TRAIN, "--workers", "2", "--ray", "auto"], "not allowed with argument"),
    ([*TRAIN, "--rollouts", "0"], "--rollouts: 0 is outside [1, 1000]"),
    ([*TRAIN, "--rollouts", "100000"], "--rollouts: 100000 is outside [1, 1000]"),
    ([*TRAIN, "--steps", "0"], "--steps: 0 must be at least 1"),
    ([*TRAIN, "--seed", "-1"], "--seed: -1 must be at least 0"),
    ([*TRAIN, "--iterations", "0"], "--iterations: 0 must be at least 1"),
    ([*TRAIN, "--time-limit", "0"], "--time-limit: 0 is outside [0.001, 1000000000.0]"),
    ([*TRAIN, "--time-limit", "1e308"], "--time-limit: 1e+308 is outside"),
    ([*TRAIN, "--time-limit", "inf"], "--time-limit: 'inf' is not a finite number"),
    ([*TRAIN, "--gap", "1"], "--gap: 1 is not a relative gap in [0, 1)"),
    ([*TRAIN, "--gap", "nan"], "--gap: 'nan' is not a finite number"),
    ([*TRAIN, "--backend", "cplex"], "--backend: invalid choice: 'cplex'"),
    ([*TRAIN, "--model", "walker"], "unknown model 'walker': not a shipped model"),
    ([*TRAIN, "--model", "no/such.toml"], "no/such.toml: no such model file"),
    ([*TRAIN, "--model", "pendubot", "--mirror"], "pendubot's model file does not declare mirror"),
    ([*TRAIN, "--vary", "wall_height"],
     "cartpole has no environment parameter 'wall_height' (its parameters: wall_distance)"),
    ([*TRAIN, "--vary", "wall_distance", "wall_distance"], "vary names each environment "
                                                           "parameter once"),
    ([*TRAIN, "--model", "pendubot", "--vary", "wall_distance"],
     "pendubot has no environment parameter 'wall_distance' (its parameters: none)"),
    ([*TRAIN, "--out", "/proc/no/run"], "output folder '/proc/no/run' is not writable"),
    ([*TRAIN, "--out", "{file}"], "is not writable"),
    ([*TRAIN, "--out", "{full}"], "is not empty and not a run directory (no config.json)"),
    ([*TRAIN, "--out", "{other_run}"], "was made with a different configuration"),
    ([*TRAIN, "--out", "{bad_config}"], "config.json is not a run configuration"),
    # lvis fit
    (["lvis", "fit", "--run", "{tmp}/nowhere", "--epochs", "5"], "is not a run directory"),
    (["lvis", "fit", "--run", "{full}", "--epochs", "5"], "is not a run directory"),
    (["lvis", "fit", "--run", "{file}", "--epochs", "5"], "is a file, not a run directory"),
    (["lvis", "fit", "--run", "{empty_run}", "--epochs", "5"], "has no samples yet"),
    (["lvis", "fit", "--run", "{empty_run}", "--epochs", "0"], "--epochs: 0 must be at least 1"),
    (["lvis", "fit", "--run", "{empty_run}", "--epochs", "-1"], "--epochs: -1 must be at least"),
    (["lvis", "fit", "--run", "{bad_ckpt}", "--epochs", "5"], "checkpoint.pt cannot be read"),
    (["lvis", "fit", "--run", "{bad_config}", "--epochs", "5"], "is not a run configuration"),
    # lvis eval
    (["lvis", "eval", "--run", "{tmp}/nowhere", "--out", "{tmp}/e"], "neither a run directory nor a shipped run"),
    (["lvis", "eval", "--run", "{empty_run}", "--out", "{tmp}/e"], "no trained nets yet"),
    (["lvis", "eval", "--run", "{bad_ckpt}", "--out", "{tmp}/e"], "checkpoint.pt cannot be read"),
    (["lvis", "eval", "--run", "{trained}", "--out", "/proc/no/e"], "is not writable"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--grid", "0"], "--grid: 0 is"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--grid", "1000"],
     "--grid: 1000 is outside [1, 101]"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--seconds", "0"],
     "--seconds: 0 is outside [0.01, 600.0]"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--seconds", "1e9"],
     "--seconds: 1e+09 is outside"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--workers", "0"],
     "--workers: 0 must be at least 1"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--slice-samples", "-1"],
     "--slice-samples: -1 is outside"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--engine", "bullet"],
     "--engine: invalid choice: 'bullet' (choose from 'lcp', 'mujoco', 'both')"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--mujoco-solref", "0.01", "1"],
     "--mujoco-solref sets MuJoCo's contact; it needs --engine mujoco or both"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--engine", "both",
      "--mujoco-solref", "0.001", "1"], "--mujoco-solref: solref time constant 0.001 s is below"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--engine", "mujoco",
      "--mujoco-solref", "0.01", "-1"], "--mujoco-solref: solref must be (time constant, damping"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--engine", "mujoco",
      "--mujoco-solref", "0.01", "nan"], "--mujoco-solref: 'nan' is not a finite number"),
    (["lvis", "eval", "--out", "{tmp}/e"], "one of the arguments --run --model is required"),
    (["lvis", "eval", "--run", "{trained}", "--model", "humanoid", "--out", "{tmp}/e"],
     "argument --model: not allowed with argument --run"),
    (["lvis", "eval", "--model", "humanoid", "--out", "{tmp}/e"],
     "--model evaluates controllers that need no trained run; name them with --controllers"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "pid", "--out", "{tmp}/e"],
     "--controllers: invalid choice: 'pid'"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "lvis", "--out", "{tmp}/e"],
     "controller 'LVIS' needs a trained 'cost' net"),
    (["lvis", "eval", "--run", "{trained}", "--controllers", "upper", "--out", "{tmp}/e"],
     "controller 'upper-bound only' needs a trained 'upper' net"),
    (["lvis", "eval", "--model", "walker", "--controllers", "lqr", "--out", "{tmp}/e"],
     "unknown model 'walker'"),
    (["lvis", "eval", "--model", "pendubot", "--controllers", "lqr", "--out", "{tmp}/e"],
     "pendubot.toml: evaluation: the model file declares no [evaluation] table"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--cells", "225",
      "--out", "{tmp}/e"], "grid cell 225 is not an index of the grid's 225 cells"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--grid", "3", "--cells",
      "9", "--out", "{tmp}/e"], "grid cell 9 is not an index of the grid's 9 cells"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--cells", "-1",
      "--out", "{tmp}/e"], "--cells: -1 must be at least 0"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--onestep-time-limit",
      "0.1", "--out", "{tmp}/e"], "the LQR policy solves none"),
    (["lvis", "eval", "--model", "cartpole", "--controllers", "mpc-lqr", "--onestep-time-limit",
      "0.1", "--out", "{tmp}/e"], "the cartpole's one step is solved exactly by enumerating"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "mpc-lqr", "--onestep-time-limit",
      "0", "--out", "{tmp}/e"], "--onestep-time-limit: 0 is outside [0.001, 60.0]"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "mpc-lqr", "--onestep-time-limit",
      "nan", "--out", "{tmp}/e"], "--onestep-time-limit: 'nan' is not a finite number"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--slice-samples", "3",
      "--out", "{tmp}/e"], "--slice-samples needs a trained run's net; it applies with --run"),
    (["lvis", "eval", "--model", "cartpole", "--controllers", "lqr", "--mirror-averaged",
      "--out", "{tmp}/e"], "--mirror-averaged needs a trained run's net"),
    (["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--out", "/proc/no/e"],
     "is not writable"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--wall-distance", "0"],
     "--wall-distance: 0 must be greater than 0"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--wall-distance", "1", "-0.5"],
     "--wall-distance: -0.5 must be greater than 0"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--wall-distance", "nan"],
     "--wall-distance: 'nan' is not a finite number"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--wall-distance", "inf"],
     "--wall-distance: 'inf' is not a finite number"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--wall-distance", "near"],
     "--wall-distance: 'near' is not a number"),
    (["lvis", "eval", "--run", "{pendubot}", "--out", "{tmp}/e", "--wall-distance", "1.0"],
     "pendubot has no environment parameter 'wall_distance' (its parameters: none)"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--wall-distance", "1.0",
      "--engine", "both"], "--wall-distance evaluates on one engine"),
    (["lvis", "eval", "--run", "{trained}", "--out", "{tmp}/e", "--fig-samples", "-1"],
     "--fig-samples: -1 is outside"),
    (["lvis", "eval", "--model", "cartpole", "--controllers", "lqr", "--wall-distance", "1.0",
      "--out", "{tmp}/e"], "--wall-distance evaluates a trained run's nets"),
    # lvis sample
    (["lvis", "sample", "--x0", "0", "0", "0"], "--x0 has 3 values; the cartpole state has 4"),
    (["lvis", "sample", "--x0", "nan", "0", "0", "0"], "--x0: 'nan' is not a finite number"),
    (["lvis", "sample", "--x0", "1.4", "0.5", "0", "0"], "pole_tip-right_wall penetrates by"),
    (["lvis", "sample", "--x0", "0", "0", "100", "0"],
     "v[cart_slide] = 100 is outside the MIQP's bounds [-20, 20]"),
    (["lvis", "sample", "--x0", "1e6", "0", "0", "0"], "q[cart_slide] = 1e+06 is outside"),
    (["lvis", "sample", "--x0", "0", "0", "0", "0", "--time-limit", "-3"],
     "--time-limit: -3 is outside [0.001"),
    (["lvis", "sample", "--x0", "0", "0", "0", "0", "--gap", "-0.1"], "--gap: -0.1 is not"),
    (["lvis", "sample", "--x0", "0", "0", "0", "0", "--backend", "foo"], "invalid choice: 'foo'"),
    (["lvis", "sample", "--model", "walker", "--x0", "0"], "unknown model 'walker'"),
    (["lvis", "sample", "--model", "pendubot", "--x0", "0", "0", "0"],
     "--x0 has 3 values; the pendubot state has 4"),
    (["lvis"], "the following arguments are required: ACTION"),
]


@pytest.mark.parametrize("argv, fragment", CLI)
def test_lvis_refuses(argv, fragment, places, capsys):
    argv = [a.format(**places) for a in argv]
    code, err = run_cli(argv, capsys)
    assert code == 2 and fragment in err and "Traceback" not in err


def test_a_refused_eval_makes_no_output_folder(places, capsys):
    out = places["tmp"] / "refused_eval"
    code, _ = run_cli(["lvis", "eval", "--model", "humanoid", "--controllers", "lqr", "--cells",
                       "999", "--out", str(out)], capsys)
    assert code == 2 and not out.exists()


def test_a_refused_train_leaves_the_folder_as_it_was(places, capsys):
    before = sorted(p.name for p in places["full"].iterdir())
    code, _ = run_cli(["lvis", "train", "--minutes", "1", "--out", str(places["full"])], capsys)
    assert code == 2 and sorted(p.name for p in places["full"].iterdir()) == before


@pytest.mark.parametrize("engine", ["mujoco", "both"])
def test_eval_without_mujoco_installed_is_refused_in_one_line(places, engine, capsys,
                                                              monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # as if not installed
    out = places["tmp"] / f"no_mujoco_{engine}"
    code, err = run_cli(["lvis", "eval", "--run", str(places["trained"]), "--out", str(out),
                         "--engine", engine], capsys)
    assert code == 2 and "Traceback" not in err and not out.exists()
    assert err.strip().splitlines() == [
        "contactmip lvis: error: the MuJoCo engine needs the 'mujoco' package (pip install "
        "mujoco): import of mujoco halted; None in sys.modules"]


def test_the_entry_point_prints_one_line():
    proc = subprocess.run([sys.executable, "-m", "contactmip", "lvis", "sample", "--x0", "0", "0",
                           "0"], capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        "contactmip lvis: error: --x0 has 3 values; the cartpole state has 4: q[cart_slide] "
        "q[pole_pivot] v[cart_slide] v[pole_pivot]"]


# -- the configurations (domain objects check themselves) ----------------------------------------
@pytest.mark.parametrize("make, fragment", [
    (lambda: SampleConfig(time_limit=0), "time limit must be None or a number > 0"),
    (lambda: SampleConfig(time_limit=float("nan")), "time limit"),
    (lambda: SampleConfig(time_limit=10 ** 400), "time limit"),
    (lambda: SampleConfig(gap=-10 ** 400), "relative gap"),
    (lambda: SampleConfig(gap=-0.01), "relative gap in [0, 1)"),
    (lambda: SampleConfig(gap=float("nan")), "relative gap"),
    (lambda: SampleConfig(backend="cplex"), "unknown back-end 'cplex'"),
    (lambda: SampleConfig(N=0), "N must be an integer >= 1"),
    (lambda: SampleConfig(threads=0), "threads must be an integer >= 1"),
    (lambda: SampleConfig(tighten="all"), "tighten must be"),
    (lambda: SampleConfig(bounds="tight"), "bounds must be one of box, reach"),
    (lambda: SampleConfig(check_rtol=-1), "tolerances"),
    (lambda: DaggerConfig(rollouts=0), "rollouts must be an integer >= 1"),
    (lambda: DaggerConfig(steps=-5), "steps must be an integer >= 1"),
    (lambda: DaggerConfig(steps=2.5), "steps must be an integer >= 1"),
    (lambda: DaggerConfig(v_sigmas=()), "at least one v_sigma"),
    (lambda: DaggerConfig(q_sigma=-1.0), "numbers >= 0"),
    (lambda: DaggerConfig(expert_prob=1.5), "expert_prob must be in [0, 1]"),
    (lambda: DaggerConfig(theta_max=0.0), "theta_max"),
    (lambda: RunConfig(model="walker"), "unknown model 'walker'"),
    (lambda: RunConfig(seed=-1), "seed must be an integer >= 0"),
    (lambda: RunConfig(train=TrainConfig(epochs=-1)), "epochs and batch size must be integers"),
    (lambda: RunConfig(train=TrainConfig(batch_size=0)), "epochs and batch size"),
    (lambda: RunConfig(train=TrainConfig(lr=0.0)), "lr > 0"),
    (lambda: RunConfig(train=TrainConfig(val_frac=1.0)), "val_frac in [0, 1)"),
    (lambda: RunConfig(hidden=(24, 0)), "hidden layer sizes"),
    (lambda: RunConfig(nets=("policy",)), "nets must hold 'cost', 'policy'"),
    (lambda: RunConfig(nets=("cost", "upper")), "nets must hold 'cost', 'policy'"),
    (lambda: RunConfig(nets=("cost", "cost")), "once each"),
    (lambda: RunConfig(vary=("wall_height",)), "no environment parameter 'wall_height'"),
    (lambda: RunConfig(model="pendubot", vary=("wall_distance",)), "pendubot has no environment"),
])
def test_configurations_refuse(make, fragment):
    with pytest.raises(InputError) as err:
        make()
    assert fragment in str(err.value)


def test_train_and_pools_refuse_bad_budgets(tmp_path):
    from contactmip.lvis.collect import LocalPool
    from contactmip.lvis.run import fit_round, train
    run = RunDir(tmp_path / "run", RunConfig())
    for minutes in (0, -1, float("nan"), float("inf")):
        with pytest.raises(InputError, match="time budget"):
            train(run, minutes, LocalPool(1))
    with pytest.raises(InputError, match="iterations"):
        train(run, 1.0, LocalPool(1), iterations=0)
    with pytest.raises(InputError, match="epochs"):
        fit_round(run, 0)
    for workers in (0, -1, 1.5):
        with pytest.raises(InputError, match="workers must be an integer >= 1"):
            LocalPool(workers)


def test_sample_defaults_follow_the_model(capsys):
    """Without --backend the CLI takes the model's measured defaults: the cart-pole's bnb with
    reach bounds, the humanoid's bnb with restrictions."""
    import argparse

    from contactmip.app.lvis import _sample_config
    from contactmip.lvis.sample import SampleConfig
    args = argparse.Namespace(model="cartpole", time_limit=3.0, gap=0.01, clock="wall",
                              backend=None)
    assert _sample_config(args) == SampleConfig(backend="bnb", bounds="reach")
    args.backend = "scip"  # the reach bounds were measured for bnb only
    assert _sample_config(args) == SampleConfig(backend="scip")
    args.backend, args.model = None, "humanoid"
    cfg = _sample_config(args)
    assert (cfg.backend, cfg.restrict) == ("bnb", "all")
    args.backend = "scip"
    assert _sample_config(args).backend == "scip"
    code, err = run_cli(["lvis", "sample", "--model", "humanoid", "--backend", "gurobi",
                         "--clock", "cpu", "--x0", *["0"] * 22], capsys)
    assert code == 2 and "clock 'cpu' needs the scip or bnb back-end" in err


def test_train_takes_the_models_dagger_set_up(tmp_path, monkeypatch, capsys):
    """`lvis train --model humanoid` stores the humanoid's pushes and 48-48 nets; options given
    on the command line win."""
    import contactmip.lvis.run as run_module
    seen = []

    def fake_train(run, minutes, pool, progress, iterations):
        seen.append(run.config)
        return {"partial": [], "iteration": 0}

    monkeypatch.setattr(run_module, "train", fake_train)
    code, err = run_cli(["lvis", "train", "--model", "humanoid", "--minutes", "1", "--steps", "7",
                         "--workers", "1", "--quiet", "--out", str(tmp_path / "h")], capsys)
    assert code == 0, err
    cfg = seen[0]
    assert cfg.dagger.steps == 7 and cfg.dagger.pushed == ("base_y", "base_z", "base_theta")
    assert cfg.hidden == (48, 48) and cfg.sample.backend == "bnb" and cfg.mirror is False
    assert (cfg.train.weight_decay, cfg.train.epochs) == (1e-3, 30)
    code, err = run_cli(["lvis", "train", "--model", "cartpole", "--minutes", "1", "--epochs",
                         "5", "--workers", "1", "--quiet", "--out", str(tmp_path / "c")], capsys)
    assert code == 0, err
    assert (seen[1].train.weight_decay, seen[1].train.epochs) == (1e-6, 5)
