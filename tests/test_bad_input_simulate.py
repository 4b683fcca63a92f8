"""Bad input to `contactmip simulate` and the simulator: a typed error naming what to fix (exit 2
from the command), before the simulation where the input decides it, and a simulated state that
cannot be trusted (a 10 s step) is an error, not a trajectory reported as checked."""
import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contactmip.app.cli import main
from contactmip.contact import (InvalidStateError, LCPFailure, PenetrationError, SimulationError,
                                Simulator, cartpole)


@pytest.fixture(scope="module")
def cp():
    return cartpole()


def run_cli(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as stop:
        code = stop.code
    out = capsys.readouterr()
    return code, out.err, out.out


CLI = [
    (["--dt", "0"], "--dt: 0 must be greater than 0"),
    (["--dt", "-0.01"], "--dt: -0.01 must be greater than 0"),
    (["--dt", "nan"], "--dt: 'nan' is not a finite number"),
    (["--dt", "abc"], "--dt: 'abc' is not a number"),
    (["--dt", "1e-9"], "gives 4e+09 steps; give between 1 and 100000"),
    (["--seconds", "0"], "--seconds: 0 must be greater than 0"),
    (["--seconds", "inf"], "--seconds: 'inf' is not a finite number"),
    (["--seconds", "0.001"], "gives 0.1 steps"),
    (["--seconds", "1e7"], "gives 1e+09 steps"),
    (["--seconds", "1e308"], "gives inf steps"),
    (["--seconds", "100"], "gives 2501 GIF frames, more than 1000"),
    (["--fps", "0"], "--fps: 0 is outside [1, 50]"),
    (["--fps", "-3"], "--fps: -3 is outside [1, 50]"),
    (["--fps", "100"], "--fps: 100 is outside [1, 50]"),
    (["--fps", "2.5"], "--fps: '2.5' is not an integer"),
    (["--v0", "1", "2", "3"], "--v0 has 3 values, cartpole has 2 velocities"),
    (["--v0", "nan"], "--v0: 'nan' is not a finite number"),
    (["--v0", "inf", "0"], "--v0: 'inf' is not a finite number"),
    (["--v0", "x"], "--v0: 'x' is not a number"),
    (["--model", "humanoid", "--v0", *["1"] * 12], "humanoid has 11 velocities"),
    (["--model", "walker"], "unknown model 'walker': not a shipped model"),
    (["--model", "no/such/model.toml"], "no/such/model.toml: no such model file"),
    (["--controller", "mpc"], "invalid choice: 'mpc'"),
    (["--contacts", "all"], "--contacts chooses the humanoid's contact pairs"),
    (["--contacts", "some", "--model", "humanoid"], "invalid choice: 'some'"),
    (["--out", "/proc/no/such"], "output folder '/proc/no/such' is not writable"),
    # the simulation itself: the first state that cannot be trusted ends it
    (["--dt", "10", "--seconds", "20"], "after step 1 (t = 10 s) contact pole_tip-right_wall is"),
    (["--v0", "1e6", "--seconds", "0.1"], "beyond the limit 0.01 m"),
]


@pytest.mark.parametrize("argv, fragment", CLI)
def test_simulate_refuses(argv, fragment, tmp_path, capsys):
    if "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "out")]
    code, err, out = run_cli(["simulate", *argv], capsys)
    assert code == 2 and fragment in err and "Traceback" not in err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_unwritable_out_fails_before_the_simulation(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    # this run would fail in its first step; the --out error comes first
    code, err, _ = run_cli(["simulate", "--dt", "10", "--seconds", "20", "--out",
                            str(blocker / "out")], capsys)
    assert code == 2 and "is not writable" in err and "after step" not in err


def test_a_short_simulation_reports_its_plant(tmp_path, capsys):
    code, err, out = run_cli(["simulate", "--seconds", "0.05", "--fps", "1", "--out",
                              str(tmp_path)], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["plant"].startswith("re-linearised") and summary["max_penetration_m"] < 0.01
    assert json.loads((tmp_path / "simulate_cartpole.json").read_text())["steps"] == 5


def test_the_fixed_plant_says_what_its_gaps_are(tmp_path, capsys):
    code, _, out = run_cli(["simulate", "--fixed", "--dt", "10", "--seconds", "20", "--fps", "1",
                            "--out", str(tmp_path)], capsys)
    assert code == 0
    summary = json.loads(out)
    assert summary["plant"].startswith("fixed linearisation at x0")
    assert max(c["value"] for c in summary["check"]["checks"]) < 1e-6  # the linear model's own gaps hold


def test_the_entry_point_prints_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "contactmip", "simulate", "--dt", "10",
                           "--seconds", "20", "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


# -- the simulator ------------------------------------------------------------------------------
@pytest.mark.parametrize("make, error, fragment", [
    (lambda cm: Simulator(cm, dt=0), InvalidStateError, "time step must be positive"),
    (lambda cm: Simulator(cm, dt=np.nan), InvalidStateError, "time step must be positive"),
    (lambda cm: Simulator(cm, max_penetration=-1), InvalidStateError, "max_penetration"),
    (lambda cm: Simulator(cm).rollout(np.zeros(4), None, -1), InvalidStateError, "steps must be"),
    (lambda cm: Simulator(cm).rollout(np.zeros(4), None, 2.5), InvalidStateError, "steps must be"),
    (lambda cm: Simulator(cm).rollout(np.zeros(3), None, 2), InvalidStateError, "3 entries"),
    (lambda cm: Simulator(cm).rollout([1.3, 0.4, 0, 0], None, 2), PenetrationError, "penetrates"),
    (lambda cm: Simulator(cm).rollout(np.zeros(4), lambda x: np.array([np.nan]), 2),
     InvalidStateError, "input is not finite"),
    (lambda cm: Simulator(cm, dt=10).rollout([0, 0, 4, 2], None, 2), SimulationError,
     "after step 1 (t = 10 s)"),
])
def test_simulator_refuses(cp, make, error, fragment):
    with pytest.raises(error, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        make(cp)


@settings(max_examples=12, deadline=None)
@given(dt=st.sampled_from([0.005, 0.01, 0.025, 0.05, 0.1, 0.5]),
       v=st.tuples(st.floats(-30, 30), st.floats(-12, 12)))
def test_a_returned_trajectory_holds_every_state_within_the_limit(cp, dt, v):
    """Either the rollout stops with a typed error at a state it cannot trust, or every state
    it returns is finite and within the limit (re-measured on the exact geometry)."""
    sim = Simulator(cp, dt=dt)
    try:
        traj = sim.rollout(np.array([0.0, 0.0, *v]), None, 30)
    except SimulationError as err:
        depth = float(str(err).split(" is ")[1].split(" m ")[0])
        assert depth > sim.max_penetration
        return
    except LCPFailure:
        return
    assert np.isfinite(traj.x).all()
    assert min(cp.gaps(x).min() for x in traj.x) >= -sim.max_penetration


def test_simulate_refuses_a_malformed_model_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("dt = -0.1\n[robot\n")
    code, err, _ = run_cli(["simulate", "--model", str(bad), "--out", str(tmp_path / "out")],
                           capsys)
    assert code == 2 and "bad.toml: not valid TOML" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_simulate_runs_a_model_file(tmp_path, capsys):
    """A robot from a model file (the shipped pendubot's file, by path) runs with no code."""
    from contactmip.contact.spec import model_path
    code, err, out = run_cli(["simulate", "--model", str(model_path("pendubot")), "--v0", "0.2",
                              "--seconds", "0.5", "--fps", "10", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    assert '"ok": true' in out and (tmp_path / "simulate_pendubot.gif").exists()
