"""The previous DAgger state's plan one step on as a warm start (lvis.sample.ShiftedPlan)."""
import json

import numpy as np
import pytest

from contactmip.contact import Simulator, cartpole, lqr
from contactmip.lvis.dagger import Resume
from contactmip.lvis.sample import Plan, SampleConfig, ShiftedPlan, make_sample_and_plan
from contactmip.lvis.trajopt import build_trajopt

CFG = SampleConfig(time_limit=None, gap=1e-3, params=(("limits/nodes", 200),))


@pytest.fixture(scope="module")
def cp():
    cm = cartpole()
    return cm, lqr(cm)


def test_on_the_plan_it_replays_the_plan_then_hands_over_to_the_lqr(cp):
    cm, L = cp
    rng = np.random.default_rng(0)
    N = 5
    plan = Plan(rng.uniform(-1, 1, (N, cm.nu)), rng.normal(size=(N + 1, cm.nx)))
    ctrl = ShiftedPlan(plan, L)
    for k in range(1, N):  # step j of the new rollout is step j + 1 of the plan
        assert np.allclose(ctrl(plan.x[k]), plan.u[k])
    off = plan.x[0] + 0.3
    assert np.allclose(ctrl(off), L(off))
    tracked = ShiftedPlan(plan, L)
    dx = np.full(cm.nx, 1e-3)
    assert np.allclose(tracked(plan.x[1] + dx), np.clip(plan.u[1] - L.K @ dx, L.u_lo, L.u_hi))


def test_the_next_state_of_a_rollout_is_warm_started_at_least_as_well_as_the_shifted_plan(cp):
    """After the expert's input is applied, the next sample's incumbent costs no more than the
    shifted plan's own rollout on the new MIQP, and the plan is the incumbent's (its first input
    is the sample's u, its states start at x0)."""
    cm, L = cp
    x0 = np.array([0.0, 0.1, 1.5, 0.5])
    s0, plan = make_sample_and_plan(cm, x0, CFG, L, key="a")
    assert plan is not None and np.allclose(plan.u[0], s0.u) and np.allclose(plan.x[0], x0)
    assert plan.u.shape == (cm.horizon, cm.nu) and plan.x.shape == (cm.horizon + 1, cm.nx)
    x1 = Simulator(cm, dt=cm.dt, relinearize=True).step(x0, np.array(s0.u)).x_next
    sim = build_trajopt(cm, x1, lqr_ctrl=L).simulate(ShiftedPlan(plan, L))
    assert sim is not None
    s1, _ = make_sample_and_plan(cm, x1, CFG, L, key="b", previous=plan)
    assert s1.J_ub <= sim[2] * (1 + 1e-9) + 1e-9
    assert s1.J_ub <= s1.ws_lqr * (1 + 1e-9) + 1e-9


def test_a_resume_carries_the_plan_through_json():
    plan = Plan(np.arange(6.0).reshape(3, 2), np.arange(8.0).reshape(4, 2))
    r = Resume(2, (0.0, 1.0), "{}", plan)
    back = Resume.from_dict(json.loads(json.dumps(r.to_dict())))
    assert back.step == 2 and np.array_equal(back.plan.u, plan.u)
    assert np.array_equal(back.plan.x, plan.x)
    assert Resume.from_dict(Resume(1, (0.0,), "{}").to_dict()).plan is None


def test_a_rollout_ends_at_a_state_deeper_than_the_samples_accept(monkeypatch):
    """The plant may drift a contact a few mm into a wall, but the sample's own rollouts (warm
    starts, the re-simulation check) refuse a start deeper than the model's tolerance: DAgger
    ends the rollout there instead of making a sample that fails its check."""
    from scipy.optimize import brentq

    import contactmip.lvis.dagger as dagger
    from contactmip.lvis.nets import MLP
    cm = cartpole()

    def deep(c):  # the cart at c: the deepest contact 2 mm inside its wall
        x = cm.x_star.copy()
        x[0] = c
        return x

    c = brentq(lambda c: cm.gaps(deep(c)).min() + 0.002, 0.0, 3.0)
    assert -0.0021 < cm.gaps(deep(c)).min() < -0.0019

    class DriftingPlant(Simulator):
        def step(self, x, u, check_penetration=True):
            s = super().step(x, u, check_penetration)
            return type(s)(**{**s.__dict__, "x_next": deep(c)})

    monkeypatch.setattr(dagger, "Simulator", DriftingPlant)
    cfg = SampleConfig(time_limit=None, gap=1e-3, params=(("limits/nodes", 30),))
    task = dagger.iteration_tasks(0, 3, MLP(4, 1).numpy(), cfg,
                                  dagger.DaggerConfig(rollouts=1, steps=4, q_sigma=0.05,
                                                        v_sigmas=(0.05,)))[0]
    seg = task.run()
    assert [s.status for s in seg.samples if s.status == "check_failed"] == []
    assert len(seg.samples) == 1


def test_a_joint_at_its_limit_to_rounding_starts_a_sample_one_past_it_ends_the_rollout():
    """A humanoid DAgger run had stopped with "q[l_arm_extension] = 0.4 outside the joint
    limits": the plant's step left the arm 5e-7 m past its stop (rounding of the LCP solve),
    which the state check accepts (``LIMIT_TOL``) but the horizon refused (1e-9). Both now use
    one tolerance; a joint further out ends the rollout (``dagger.advance``)."""
    from contactmip.contact import StateBoundsError, add_horizon, load_model
    from contactmip.contact.model import LIMIT_TOL
    from contactmip.lvis import dagger
    from contactmip.mip import Model

    cm = load_model("humanoid")
    j = cm.robot.joint_index("l_arm_extension")
    lcs = cm.lcs(cm.x_star)

    def at(offset):
        x = cm.x_star.copy()
        x[j] = cm.q_lo[j] - offset
        return x

    for offset in (0.0, 0.5 * LIMIT_TOL):
        add_horizon(Model(), lcs, at(offset), 2, contact_model=cm)  # no error
    with pytest.raises(StateBoundsError, match="l_arm_extension"):
        add_horizon(Model(), lcs, at(2 * LIMIT_TOL), 2, contact_model=cm)

    class Plant:  # a plant step that lands the arm `offset` past its stop
        def __init__(self, offset):
            self.offset = offset

        def step(self, x, u, check_penetration=True):
            return type("Step", (), {"x_next": at(self.offset)})()

    u = cm.u_star
    assert dagger.advance(cm, Plant(0.5 * LIMIT_TOL), cm.x_star, u, np.pi / 4) is not None
    assert dagger.advance(cm, Plant(1e-3), cm.x_star, u, np.pi / 4) is None
