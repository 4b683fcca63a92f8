"""The LVIS evaluation grid in MuJoCo (issue 24): the shipped cart-pole run's controllers run
unchanged on the independent engine, a push LQR-MPC stabilises on the LCP plant is stabilised
there too, MuJoCo's failures end an episode with their reason, and `--engine both` writes both
grids (each the same as the engine's own grid)."""
import json

import numpy as np
import pytest
from matplotlib.image import imread

from contactmip.contact import MujocoOptions, MujocoSimulator, SimulationError, humanoid
from contactmip.errors import InputError
from contactmip.lvis import shipped
from contactmip.lvis.collect import LocalPool, model_by_name
from contactmip.lvis.evaluate import (CONTROLLERS, episode, evaluate_grid, grid_axes,
                                      grid_states, make_controller, stabilised)
from contactmip.lvis.run import RunDir
from contactmip.viz.lvis import cost_grids


@pytest.fixture(scope="module")
def setup():
    cm, L = model_by_name("cartpole")
    return cm, L, RunDir(shipped.resolve("cartpole")).nets()


# centre, a small push, and a fast run at the right wall (11 x 11 grid, row-major)
CELLS = (60, 49, 120)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_controller_runs_in_mujoco_with_finite_states(setup, controller):
    cm, L, nets = setup
    X0 = grid_states(cm, 11)[list(CELLS)]
    for x0 in X0:
        cost, x, ticks, failed, X = episode(cm, make_controller(controller, cm, L, nets), x0,
                                            seconds=1.0, engine="mujoco")
        assert np.isfinite(X).all() and np.isfinite(cost) and X.shape == (ticks + 1, cm.nx)
        assert ticks == 100 or failed  # a run cut short says why
        assert np.array_equal(X[0], x0) and np.array_equal(X[-1], x)


def test_a_small_push_lqr_mpc_stabilises_on_the_lcp_plant_is_stabilised_in_mujoco(setup):
    cm, L, nets = setup
    stored = shipped.stored_eval("cartpole")["runs"]["MPC + LQR"]
    small = [r for r in stored if r["stabilised"] and 0 < abs(r["x0"][2]) <= 1.6
             and 0 < abs(r["x0"][3]) <= 0.63]
    assert small  # the grid's nearest cells to rest
    for r in small[:2]:
        for engine in ("lcp", "mujoco"):
            cost, x, ticks, failed, _ = episode(cm, make_controller("MPC + LQR", cm, L, nets),
                                                r["x0"], engine=engine)
            assert ticks == 400 and stabilised(cost, x, failed), (engine, r["x0"], cost, x)


def test_a_diverging_mujoco_step_is_a_failure_not_a_reset_to_rest(setup, tmp_path, capfd,
                                                                 monkeypatch):
    cm, *_ = setup
    monkeypatch.chdir(tmp_path)
    x0 = [0.0, 0.0, 0.0, 1e6]  # MuJoCo resets such a state to qpos0 (the upright rest)
    with pytest.raises(SimulationError, match="MuJoCo diverged .* QACC"):
        MujocoSimulator(cm, dt=0.01).step(x0, [0.0], check_penetration=False)
    out = capfd.readouterr()  # the warning is in the error, not printed nor logged
    assert "WARNING" not in out.out + out.err and not list(tmp_path.iterdir())
    cost, x, ticks, failed, _ = episode(cm, lambda x: np.zeros(1), x0, 0.1, engine="mujoco")
    assert ticks == 0 and failed.startswith("plant at tick 0") and "diverged" in failed
    assert not stabilised(cost, x, failed)


def test_a_contact_deeper_than_the_limit_ends_the_episode(setup):
    cm, *_ = setup
    soft = MujocoOptions(solref=(0.05, 1.0))  # 10x softer: a fast tip sinks centimetres
    cost, x, ticks, failed, X = episode(cm, lambda x: np.zeros(1), [0, 0, 8, np.pi], 1.0,
                                        engine="mujoco", mujoco=soft)
    assert "beyond the limit 0.01 m" in failed and 0 < ticks < 100
    assert cm.gaps(X[-1]).min() >= -0.01  # the last state kept is within the limit
    assert not stabilised(cost, x, failed)


def test_an_unknown_engine_is_refused(setup):
    cm, L, nets = setup
    with pytest.raises(InputError, match="unknown engine 'bullet'; the engines are lcp, mujoco"):
        episode(cm, make_controller("MPC + LQR", cm, L, nets), np.zeros(4), engine="bullet")
    with pytest.raises(InputError, match="unknown engine"):
        evaluate_grid(nets, grid=1, engine="rigid")


def test_engine_both_writes_both_grids(setup, tmp_path, capsys):
    from contactmip.app.cli import main
    cm, L, nets = setup
    argv = ["lvis", "eval", "--run", "cartpole", "--grid", "2", "--seconds", "0.3",
            "--workers", "1", "--no-figures", "--out", str(tmp_path)]
    assert main([*argv, "--engine", "both"]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert printed[0].split("  ")[0] == "controller" and "mujoco: stabilised" in printed[0]
    report = json.loads((tmp_path / "eval.json").read_text())
    summary = report["summary"]
    assert json.loads(printed[-1]) == summary
    assert set(summary["engines"]) == {"lcp", "mujoco"}
    assert summary["controllers"] == summary["engines"]["lcp"]["controllers"]
    assert summary["engines"]["mujoco"]["options"]["solref"] == list(MujocoOptions().solref)
    for engine, key in (("lcp", "runs"), ("mujoco", "runs_mujoco")):
        assert set(report[key]) == set(CONTROLLERS)
        alone = evaluate_grid(nets, grid=2, seconds=0.3, pool=LocalPool(1), engine=engine)
        for c in CONTROLLERS:
            runs = report[key][c]
            assert [r["index"] for r in runs] == [0, 1, 2, 3]
            assert [r["cost"] for r in runs] == pytest.approx([r["cost"] for r in alone[c]])
            assert [r["stabilised"] for r in runs] == [r["stabilised"] for r in alone[c]]
            assert summary["engines"][engine]["controllers"][c]["stabilised"] == sum(
                r["stabilised"] for r in runs)
            assert all(np.isfinite(r["final"]).all() for r in runs)
    # the Fig. 5-7 grid shows the engines side by side: one row of panels each
    one = cost_grids({"lcp": report["runs"]}, grid_axes("cartpole", 2), tmp_path / "one.png")
    two = cost_grids({"lcp": report["runs"], "mujoco": report["runs_mujoco"]},
                     grid_axes("cartpole", 2),
                     tmp_path / "two.png")
    assert imread(two).shape[0] == 2 * imread(one).shape[0]


def test_the_engine_path_takes_any_contact_model():
    """The humanoid (no LVIS run yet) on both plants, holding its nominal input for 0.2 s: the
    episodes run to the end and accumulate the same cost to a few per cent."""
    hm = humanoid()
    costs = {}
    for engine in ("lcp", "mujoco"):
        cost, x, ticks, failed, X = episode(hm, lambda x: hm.u_star, hm.x_star, 0.2,
                                            engine=engine)
        assert ticks == 20 and not failed and np.isfinite(X).all()
        costs[engine] = cost
    assert costs["mujoco"] == pytest.approx(costs["lcp"], rel=0.05) and costs["lcp"] > 0
