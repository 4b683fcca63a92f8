"""The multi-input one-step controller (thesis 5.3.4, ``lvis.onestep.OneStepMIQP``) against the
horizon-1 MIQP built fresh by ``contact.add_horizon`` and solved to a 1e-6 gap: same cost on
sampled ticks of humanoid and cart-pole rollouts, its answer feasible for the fresh MIQP's rows
(so it is the input of a step of the contact dynamics), and on the cart-pole the same cost as
the mode enumeration."""
from dataclasses import replace

import numpy as np
import pytest

from contactmip.contact import (InvalidStateError, Simulator, add_horizon, cartpole, humanoid,
                                lqr, to_vector)
from contactmip.errors import InputError
from contactmip.lvis.controllers import (OneStep, lvis_controller, mpc_lqr_controller,
                                         one_step_solver)
from contactmip.lvis.errors import NoContactModeError, OneStepLimitError
from contactmip.lvis.nets import MLP
from contactmip.lvis.onestep import OneStepMIQP
from contactmip.mip import Model, solve

GAP = 1e-6


@pytest.fixture(scope="module")
def hum():
    cm = humanoid()
    return cm, lqr(cm)


@pytest.fixture(scope="module")
def cp():
    cm = cartpole()
    return cm, lqr(cm)


def pushed_rollout(cm, L, push, steps):
    """States of the LQR driving the pushed model on the re-linearised plant at 100 Hz."""
    x0 = cm.x_star.copy()
    x0[cm.n:cm.n + push.size] = push
    return Simulator(cm, dt=0.01, relinearize=True).rollout(x0, L, steps).x


def fresh(cm, x, W, g):
    """The horizon-1 MIQP from add_horizon, as a compiled model, and its horizon."""
    m = Model("one-step", problem_class="contact")
    hz = add_horizon(m, cm.lcs(x), x, 1, contact_model=cm)
    m.add_cost_quadform(hz.x[1] - cm.x_star, W)
    m.add_cost_quadform(hz.u - cm.u_star, cm.R)
    m.add_cost_linear(g @ (hz.x[1] - cm.x_star))
    return m.compile(), hz


def assert_matches_fresh(cm, x, W, g, step, backend="bnb"):
    std, hz = fresh(cm, x, W, g)
    ref = solve(std, backend, gap=GAP, time_limit=120)
    assert ref.status == "optimal" and step.status == "optimal"
    assert abs(step.cost - ref.objective) <= 1e-5 * max(1.0, abs(ref.objective))
    # the answer itself, written into the fresh MIQP's columns: its rows hold and its cost is
    # the one claimed (the input may differ from the reference's where the optimum is not unique)
    point = to_vector({hz.x: np.vstack([x, step.x1]), hz.u: step.u[None], hz.w: step.w[None],
                       hz.z: step.mode[None].astype(float)}, std.n)
    assert max(std.residuals(point).values()) <= 1e-5
    assert abs(std.objective(point) - step.cost) <= 1e-6 * max(1.0, abs(step.cost))


@pytest.mark.parametrize("push,seed", [(np.array([0.5, 0.0, 0.9]), 3),
                                       (np.array([-1.2, 0.0, -2.5]), 4)])
def test_humanoid_ticks_equal_the_fresh_miqp(hum, push, seed):
    """Ticks of a pushed rollout through one controller (the Session's in-place path, with
    the mode rows the fresh MIQP does not have), MPC + LQR and LVIS-like linear terms; the
    answers use contacts (a foot's normal force), so the mode rows are not idle."""
    cm, L = hum
    X = pushed_rollout(cm, L, push, 60)
    ctl = OneStepMIQP(cm)
    g = np.random.default_rng(seed).normal(size=cm.nx) * 5
    lcs = cm.lcs(cm.x_star)
    touching = 0
    for k, gk in ((20, np.zeros(cm.nx)), (40, g), (60, np.zeros(cm.nx))):
        W = cm.Q + L.S if not gk.any() else cm.Q
        step = ctl.solve(X[k], W, gk, cm.R)
        assert_matches_fresh(cm, X[k], W, gk, step)
        assert ((step.u >= cm.u_lo - 1e-9) & (step.u <= cm.u_hi + 1e-9)).all()
        touching += bool(step.mode[lcs.slices["cn"]].any())
    assert touching >= 1


@pytest.mark.parametrize("backend", ["scip", "bnb"])
def test_cartpole_ticks_equal_the_fresh_miqp_and_the_enumeration(cp, backend):
    cm, L = cp
    X = pushed_rollout(cm, L, np.array([3.0, 2.5]), 120)  # reaches the right wall
    ctl, enum = OneStepMIQP(cm), OneStep(cm)
    rng = np.random.default_rng(5)
    for k in range(0, 121, 30):
        for W, g in ((cm.Q + L.S, np.zeros(4)), (cm.Q, rng.normal(size=4) * 50)):
            step = ctl.solve(X[k], W, g, cm.R)
            assert_matches_fresh(cm, X[k], W, g, step, backend)
            e = enum.solve(X[k], W, g, cm.R)
            assert abs(step.cost - e.cost) <= 1e-5 * max(1.0, abs(e.cost))


def test_factory_picks_by_model(cp, hum):
    assert one_step_solver(cp[0]).method == "enumeration"
    assert one_step_solver(hum[0]).method == "miqp"
    assert one_step_solver(cp[0], method="miqp").method == "miqp"
    with pytest.raises(NoContactModeError):
        one_step_solver(hum[0], method="enumeration")
    with pytest.raises(ValueError):
        one_step_solver(cp[0], method="fast")


def test_bad_inputs_are_typed_errors_before_any_solve(hum):
    cm, L = hum
    ctl = OneStepMIQP(cm)
    W, g, x = cm.Q + L.S, np.zeros(cm.nx), cm.x_star.copy()
    with pytest.raises(InvalidStateError, match="entries"):
        ctl.solve(x[:-1], W, g, cm.R)
    bad = x.copy()
    bad[3] = np.nan
    with pytest.raises(InvalidStateError, match="not finite"):
        ctl.solve(bad, W, g, cm.R)
    with pytest.raises(InputError, match="g is not finite"):
        ctl.solve(x, W, np.full(cm.nx, np.nan), cm.R)
    with pytest.raises(InputError, match="W has shape"):
        ctl.solve(x, W[:3, :3], g, cm.R)
    assert ctl.session is None  # nothing was compiled or solved
    with pytest.raises(InputError, match="time step"):
        OneStepMIQP(cm, dt=-1.0)
    with pytest.raises(InputError, match="start"):
        OneStepMIQP(cm, start="lqr")


def test_a_tick_at_its_limit_returns_a_checked_incumbent_or_a_typed_failure(hum):
    """Whichever way the clock falls: an answer feasible for the tick's rows and no cheaper
    than the optimum, or OneStepLimitError."""
    cm, L = hum
    X = pushed_rollout(cm, L, np.array([0.5, 0.0, 0.9]), 41)
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    exact = OneStepMIQP(cm).solve(X[41], W, g, cm.R)
    ctl = OneStepMIQP(cm, time_limit=1e-4)
    answers = {}
    for i, x in enumerate((X[40], X[41])):  # the second tick starts from the first one's answer
        try:
            step = ctl.solve(x, W, g, cm.R)
        except OneStepLimitError as err:
            assert "no feasible input" in str(err)
            continue
        std, hz = fresh(cm, x, W, g)
        point = to_vector({hz.x: np.vstack([x, step.x1]), hz.u: step.u[None],
                           hz.w: step.w[None], hz.z: step.mode[None].astype(float)}, std.n)
        assert max(std.residuals(point).values()) <= 1e-5
        assert step.bound <= step.cost + 1e-9
        answers[i] = step
    if 1 in answers:
        assert answers[1].cost >= exact.cost - 1e-5 * max(1.0, abs(exact.cost))


def test_controllers_drive_the_humanoid(hum):
    """Both controllers on the humanoid, each tick capped (an answer or a typed failure)."""
    cm, L = hum
    ctrl = mpc_lqr_controller(cm, L, time_limit=30.0)
    assert ctrl.step.method == "miqp"
    x0 = cm.x_star.copy()
    x0[cm.n] = 0.05
    traj = Simulator(cm, dt=0.01, relinearize=True).rollout(x0, ctrl, 2)
    assert len(ctrl.latency) == 2 and np.isfinite(traj.x).all()
    lv = lvis_controller(cm, MLP(cm.nx).numpy(), time_limit=30.0)
    u = lv(x0)
    assert u.shape == (cm.nu,) and lv.step.method == "miqp"


def test_no_incumbent_or_a_bad_answer_is_a_typed_failure(cp, monkeypatch):
    """The wrapper's own decisions, on Session results made to order: none found within the
    limit, and an answer that violates the tick's rows."""
    from contactmip.mip import Result
    from contactmip.mip.bnb import Session

    cm, L = cp
    x, W, g = np.array([0.1, 0.05, 0.5, 0.2]), cm.Q + L.S, np.zeros(4)
    ctl = OneStepMIQP(cm, time_limit=1.0)
    monkeypatch.setattr(ctl, "_simulated_start", lambda *a: None)
    std = ctl.model(x, W, cm.R, g)
    answers = [Result(status="time_limit", x=None, objective=np.inf, bound=0.0, time=1.0, nodes=3,
                      backend="bnb", std=std)]
    monkeypatch.setattr(Session, "solve", lambda self, **kw: answers[0])
    with pytest.raises(OneStepLimitError, match="no feasible input"):
        ctl.solve(x, W, g, cm.R)
    bad = np.zeros(std.n)  # x1 = 0 breaks the dynamics rows from x
    answers[0] = Result(status="time_limit", x=bad, objective=std.objective(bad), bound=0.0,
                         time=1.0, nodes=3, backend="bnb", std=std)
    with pytest.raises(OneStepLimitError, match="re-check"):
        ctl.solve(x, W, g, cm.R)


def test_an_answer_missing_the_recheck_by_its_rounding_is_polished(hum, monkeypatch):
    """The search's point with the forces of its z = 0 pairs left at int_tol * w_max (what a
    rounded node point carries): the tick returns the modes made exact, within the gap of the
    optimum, and the re-check passes."""
    from contactmip.mip.bnb import Session

    cm, L = hum
    X = pushed_rollout(cm, L, np.array([0.5, 0.0, 0.9]), 30)
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    exact = OneStepMIQP(cm).solve(X[30], W, g, cm.R)
    ctl = OneStepMIQP(cm)
    monkeypatch.setattr(ctl, "_simulated_start", lambda *a: None)
    real = Session.solve

    def rounded(self, **kw):
        res = real(self, **kw)
        x = res.x.copy()
        c = ctl.cols
        off = np.round(x[c["z"]]) == 0
        x[c["w"]] = np.where(off, 0.5e-5 * ctl.w_max, x[c["w"]])
        return replace(res, x=x)
    monkeypatch.setattr(Session, "solve", rounded)
    step = ctl.solve(X[30], W, g, cm.R)
    assert step.status == "optimal"
    assert abs(step.cost - exact.cost) <= 1e-5 * max(1.0, abs(exact.cost))
    assert_matches_fresh(cm, X[30], W, g, step)


def test_a_repaired_answer_that_leaves_the_gap_is_kept_as_stalled():
    """The repair of a rounding miss can move the cost past the proven gap (a humanoid LVIS
    tick: 1.2e-6 against 1e-6, which had ended the run with an error): the repaired point is
    the answer, with the search's bound and status "stalled"; within the gap it stays optimal,
    and a time-limited answer keeps its status."""
    from contactmip.lvis.onestep import repaired
    from contactmip.mip.result import Result

    res = Result(status="optimal", x=np.zeros(2), objective=5216.8315, bound=5216.8264, time=0.1,
                 nodes=355, backend="bnb", message="bnb: gap 9.89e-07 proven")
    out = repaired(res, np.ones(2), 5216.8328, 1e-6)
    assert (out.status, out.bound, out.objective) == ("stalled", 5216.8264, 5216.8328)
    assert np.array_equal(out.x, np.ones(2)) and "1.23e-06" in out.message
    assert repaired(res, np.ones(2), 5216.8300, 1e-6).status == "optimal"
    assert repaired(replace(res, status="time_limit"), np.ones(2), 6000.0, 1e-6).status == \
        "time_limit"


def test_humanoid_ticks_need_no_engine_iteration_limit_or_highs(hum):
    """Ticks 4-39 of the benchmark's seed-11 rollout (the tuning ticks, one controller from
    tick 4): before the divergence exit (``dualqp.ldp_solve``'s ``mu_diverged``) a node QP of
    ticks 17 and 21 each ran to the sparse engine's 10^4-iteration cap with diverging
    multipliers (|mu| ~1e13) and went to HiGHS; now none fails, and the engine's own rays
    certify (nearly) every node it calls infeasible. Answers checked against the fresh MIQP.
    Without the cutoff stop (``cutoff_stop``), which ends most infeasible node QPs on their
    dual objective before any ray."""
    from bench.bnb.onestep import rollout_states

    cm, L = hum
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    X, _ = rollout_states(cm, L, np.random.default_rng(11), 40)
    ctl = OneStepMIQP(cm, settings={"cutoff_stop": None})
    fails = infeasible = certified = 0
    for k in range(4, 40):
        step = ctl.solve(X[k], W, g, cm.R)
        st = ctl.session.search.solver.stats
        fails += st["qp_fail"]
        infeasible += st["qp_infeasible"]
        certified += st["qp_ray_certified"]
        if k in (17, 21):
            assert_matches_fresh(cm, X[k], W, g, step)
    assert infeasible > 0 and fails == 0 and certified >= 0.9 * infeasible


def test_humanoid_leaves_off_their_rows_by_the_engine_tolerance_need_no_highs(hum):
    """Ticks 4-15 of the seed-12 tuning rollout: about one leaf per tick (every integer fixed)
    had a QP point off its big-M rows by the sparse engine's scaled primal tolerance, failed
    the incumbent check and went to HiGHS (a Farkas LP and a QP, ~4 ms); re-solved from the
    same working set at a tight tolerance (``NodeSolver.solve_tight``) they verify, and no
    HiGHS QP is asked. The answers equal the fresh MIQP's."""
    from bench.bnb.onestep import rollout_states

    cm, L = hum
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    X, _ = rollout_states(cm, L, np.random.default_rng(12), 16)
    ctl = OneStepMIQP(cm, mode_start=False)  # (the previous modes' start skips most such leaves)
    tight = highs = 0
    for k in range(4, 16):
        step = ctl.solve(X[k], W, g, cm.R)
        tight += ctl.session.search.stats["tight_leaves"]
        highs += sum(ctl.session.search.solver.stats[f"{m}_qp"] for m in ("highs", "clarabel"))
        if k in (8, 15):
            assert_matches_fresh(cm, X[k], W, g, step)
    assert tight >= 3 and highs == 0


def test_a_start_off_its_rows_within_the_recheck_never_undercuts_the_optimum(hum):
    """Tick 34 of a benchmark rollout (seed 2769148740, found by a benchmark run, not tuned
    on): the previous modes' completion had row residuals of 6e-6, inside the 1e-5 re-check,
    and cost 7.9e-6 (relative) less than the tick's optimum, so the search "proved" it. With
    incumbents held to ``onestep.POINT_TOL`` the answer is within the gap of the fresh
    model's optimum, from above."""
    from bench.bnb.onestep import rollout_states
    from contactmip.lvis.onestep import POINT_TOL

    cm, L = hum
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    X, _ = rollout_states(cm, L, np.random.default_rng(2769148740), 35)
    ctl = OneStepMIQP(cm, time_limit=2)
    for k in range(35):
        step = ctl.solve(X[k], W, g, cm.R)
    std = ctl.model(X[34], W, cm.R, g)
    c = ctl.cols
    point = np.zeros(std.n)
    point[c["x1"]], point[c["u"]], point[c["w"]], point[c["z"]] = step.x1, step.u, step.w, step.mode
    point[-1] = g @ (step.x1 - cm.x_star)
    assert max(std.residuals(point).values()) <= POINT_TOL
    ref = solve(std, "bnb", gap=1e-9, time_limit=120)
    assert ref.status == "optimal"
    assert step.cost >= ref.bound - 1e-6 * abs(ref.bound)
    assert step.cost - ref.objective <= 1e-6 * abs(ref.objective)


def test_humanoid_ticks_with_the_cutoff_stop_match_those_without(hum):
    """Ticks 4-15 of the seed-12 tuning rollout: node QPs that end at the cutoff on their dual
    objective (``cutoff_stop``, the controller's default) leave each tick's proven optimum
    within the gap of the full solves' and take fewer engine iterations."""
    from bench.bnb.onestep import rollout_states

    cm, L = hum
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    X, _ = rollout_states(cm, L, np.random.default_rng(12), 16)
    stop, full = OneStepMIQP(cm), OneStepMIQP(cm, settings={"cutoff_stop": None})
    stops, iterations = [0, 0], [0, 0]
    for k in range(4, 16):
        a, b = stop.solve(X[k], W, g, cm.R), full.solve(X[k], W, g, cm.R)
        assert a.status == b.status == "optimal"
        assert abs(a.cost - b.cost) <= 1e-6 * max(abs(a.cost), abs(b.cost))
        for i, ctl in enumerate((stop, full)):
            stops[i] += ctl.session.search.solver.stats["cutoff_stops"]
            iterations[i] += ctl.session.search.solver.stats["qp_iterations"]
    assert stops[0] >= 20 and stops[1] == 0 and iterations[0] < iterations[1]
