"""Interval samples (thesis 5.3.2): the two checks on real samples, and that they catch a lie."""
import dataclasses
import json

import numpy as np
import pytest

from contactmip.contact import cartpole, lqr
from contactmip.lvis.errors import SampleCheckError
from contactmip.lvis.sample import SampleConfig, check_sample, make_sample
from contactmip.lvis.trajopt import build_trajopt
from contactmip.mip import solve

CFG = SampleConfig(time_limit=2.0, gap=0.01)


@pytest.fixture(scope="module")
def cp():
    cm = cartpole()
    return cm, lqr(cm)


@pytest.mark.parametrize("x0", [[0.0, 0.0, 0.0, 1.0], [0.1, -0.05, 0.5, 0.3]])
def test_real_samples_pass_their_checks(cp, x0):
    cm, L = cp
    s = make_sample(cm, x0, CFG, L, key="t")
    assert s.usable and s.J_lb <= s.J_ub + 1e-9
    # the interval contains the optimum: it is at most the LQR warm start's cost
    assert s.J_ub <= s.ws_lqr + 1e-6
    assert abs(s.resim_cost - s.J_ub) <= 1e-3 * s.J_ub
    assert -20.0 - 1e-9 <= s.u[0] <= 20.0 + 1e-9
    assert s.N == 20 and s.dt == 0.025 and s.walls == [-1.5, -1.5]


def test_a_warm_start_controller_without_a_feasible_mode_is_skipped(cp):
    """A candidate (e.g. the learned one-step controller) that finds no contact mode somewhere
    on its rollout is no warm start; the others are still compared."""
    from contactmip.lvis.errors import NoContactModeError
    cm, L = cp
    to = build_trajopt(cm, [0.0, 0.0, 0.0, 1.0], lqr_ctrl=L)

    def stuck(x):
        raise NoContactModeError("no contact mode of the one-step problem is feasible")
    name, ws, cost, costs = to.best_warm_start({"stuck": stuck, "lqr": L})
    assert name == "lqr" and ws is not None and np.isfinite(cost)
    assert costs["stuck"] == np.inf


def test_a_warm_start_rollout_whose_lcp_fails_is_skipped(cp, monkeypatch):
    """A rollout whose step's LCP Lemke cannot solve to tolerance (a humanoid DAgger run ended
    on one: residual 3.5e-7 against 2.2e-7) is no warm start, not an error of the sample."""
    from contactmip.contact import LCPFailure
    cm, L = cp
    to = build_trajopt(cm, [0.0, 0.0, 0.0, 1.0], lqr_ctrl=L)
    real = type(to.simulator).rollout

    def rollout(sim, x0, controller, n):
        if controller is not L:
            raise LCPFailure("Lemke: final residual 3.51e-07 above tolerance 2.16e-07")
        return real(sim, x0, controller, n)
    monkeypatch.setattr(type(to.simulator), "rollout", rollout)
    name, ws, cost, costs = to.best_warm_start({"failing": lambda x: L(x), "lqr": L})
    assert name == "lqr" and np.isfinite(cost) and costs["failing"] == np.inf


def test_checks_reject_a_wrong_upper_bound_and_a_crossed_interval(cp):
    cm, L = cp
    to = build_trajopt(cm, [0.0, 0.0, 0.0, 1.0], lqr_ctrl=L)
    _, ws, _, _ = to.best_warm_start({"lqr": L})
    res = solve(to.model, "scip", time_limit=2.0, gap=0.01, warm_start=ws)
    good = make_sample(cm, [0.0, 0.0, 0.0, 1.0], CFG, L, key="ok")
    assert check_sample(to, res, good, CFG).ok
    liar = dataclasses.replace(good, J_ub=res.objective * 0.9, J_lb=res.objective * 0.5)
    report = check_sample(to, res, liar, CFG)
    assert report.failures == ["resimulated"] and "re-simulated" in report["resimulated"].detail
    assert report["resimulated"].value == pytest.approx(res.objective, rel=1e-3)
    crossed = dataclasses.replace(good, J_lb=good.J_ub * 1.5)
    assert check_sample(to, res, crossed, CFG).failures == ["interval"]



def test_a_sample_whose_upper_bound_is_false_is_refused(cp, monkeypatch):
    """make_sample raises when its check fails: a solve that claims a cost 10 % under what its
    inputs really cost (the re-simulation catches it)."""
    import contactmip.lvis.sample as sample_module
    cm, L = cp
    honest = sample_module.solve_sample

    def lying(to, ws, config):
        r = honest(to, ws, config)
        return dataclasses.replace(r, objective=0.9 * r.objective, bound=0.5 * r.objective)

    monkeypatch.setattr(sample_module, "solve_sample", lying)
    with pytest.raises(SampleCheckError, match="failed its checks: J_ub .* vs its re-simulated"):
        make_sample(cm, [0.0, 0.0, 0.0, 1.0], CFG, L, key="liar")


def test_sample_cli_prints_one_json_line(capsys):
    from contactmip.app.cli import main
    assert main(["lvis", "sample", "--model", "cartpole", "--x0", "0", "0", "0", "1",
                 "--time-limit", "2"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    row = json.loads(lines[0])
    for k in ("J_lb", "J_ub", "gap", "status", "u"):
        assert k in row
    assert row["J_lb"] <= row["J_ub"]
    assert np.isclose(row["gap"], (row["J_ub"] - row["J_lb"]) / row["J_ub"], atol=1e-9)


def test_where_lemke_follows_another_lcp_solution_the_incumbents_own_trajectory_is_checked(
        cp, monkeypatch):
    """A step's LCP with friction and several contacts can have more than one solution: an
    open-loop re-simulation that diverges from an incumbent whose own states, inputs and forces
    solve every step's LCP still certifies J_ub; with one force changed it does not."""
    from contactmip.lvis.sample import lcs_trajectory_cost
    cm, L = cp
    x0 = [0.0, 0.0, 0.0, 1.0]
    to = build_trajopt(cm, x0, lqr_ctrl=L)
    _, ws, _, _ = to.best_warm_start({"lqr": L})
    res = solve(to.model, "scip", time_limit=2.0, gap=0.01, warm_start=ws)
    good = make_sample(cm, x0, CFG, L, key="ok")
    good = dataclasses.replace(good, J_ub=res.objective)
    assert lcs_trajectory_cost(to, res) == pytest.approx(res.objective, rel=1e-6)
    honest = to.simulator.rollout

    def other_solution(x, ctrl, steps):  # as if Lemke had picked another solution at step 1
        traj = honest(x, ctrl, steps)
        traj.x[2:] += 0.05
        return traj

    monkeypatch.setattr(to.simulator, "rollout", other_solution)
    report = check_sample(to, res, good, CFG)
    assert report.ok and "own trajectory solves every step's LCP" in report["resimulated"].detail
    assert report["resimulated"].value == pytest.approx(res.objective, rel=1e-6)
    # the same with one force of the incumbent changed at one step: no longer an LCS trajectory
    w = to.horizon.w.idx[3][0]
    x = res.x.copy()
    x[w] += 0.5
    bad = dataclasses.replace(res, x=x)
    assert lcs_trajectory_cost(to, bad) is None
    assert check_sample(to, bad, good, CFG).failures == ["resimulated"]
    # and a liar is still a liar: its own trajectory costs what the re-simulation says
    liar = dataclasses.replace(good, J_ub=res.objective * 0.9, J_lb=res.objective * 0.5)
    assert check_sample(to, res, liar, CFG).failures == ["resimulated"]
