"""Per-model sample defaults (``SampleConfig.for_model``, measured in docs/tuning.md): each model
gets the row it was measured for and no other, and samples made under them pass their checks."""
from functools import lru_cache

import pytest

from contactmip.contact import CartPoleConfig, HumanoidConfig, cartpole, humanoid, load_model, lqr
from contactmip.errors import InputError
from contactmip.lvis.sample import MODEL_DEFAULTS, SampleConfig, make_sample


@lru_cache(maxsize=None)
def model(name: str):
    cm = {"humanoid": lambda: humanoid(HumanoidConfig()), "cartpole": cartpole,
          "frictionless": lambda: cartpole(CartPoleConfig.frictionless()),
          "pendubot": lambda: load_model("pendubot")}[name]()
    return cm, lqr(cm)


def test_each_model_gets_the_defaults_measured_for_it():
    hum, cp, free, pend = (model(n)[0] for n in ("humanoid", "cartpole", "frictionless",
                                                 "pendubot"))
    assert SampleConfig.for_model(hum) == SampleConfig(backend="bnb", restrict="all",
                                                       restrict_share=0.5)
    assert SampleConfig.for_model(free) == SampleConfig(backend="bnb", bounds="reach")
    # the cart-pole with friction (measured with its mode rows) and the pendubot, one input
    assert SampleConfig.for_model(cp) == SampleConfig(backend="bnb", bounds="reach")
    assert pend.nu == 1 and any(c.surface.mu > 0 for c in pend.contacts)
    assert SampleConfig.for_model(pend) == SampleConfig(backend="bnb", bounds="reach")
    assert SampleConfig.for_model(hum).bounds == "box"
    # the class defaults, which stored runs' configs mean, stay SCIP
    assert SampleConfig().backend == "scip"
    # the rows are tried in order: the humanoid has friction and several inputs
    assert [name for name, test, _ in MODEL_DEFAULTS if test(hum)][0].startswith("several")


def test_overrides_win_over_the_model_defaults():
    cm = model("humanoid")[0]
    cfg = SampleConfig.for_model(cm, time_limit=1.0, restrict="none")
    assert (cfg.backend, cfg.restrict, cfg.time_limit) == ("bnb", "none", 1.0)
    with pytest.raises(InputError, match="unknown sample config fields"):
        SampleConfig.for_model(cm, time_limt=1.0)
    # written out and read back, a run's stored config means the same
    assert SampleConfig.from_dict(SampleConfig.for_model(cm).to_dict()) == \
        SampleConfig.for_model(cm)


def pushed(cm, index, v):
    x = cm.x_star.copy()
    x[cm.n + index] += v
    return x


@pytest.mark.parametrize("name, index, v", [("humanoid", "base_y", 0.5),
                                            ("frictionless", 0, 1.5)])
def test_samples_under_the_model_defaults_pass_their_checks(name, index, v):
    cm, L = model(name)
    if isinstance(index, str):
        index = cm.robot.joint_index(index)
    cfg = SampleConfig.for_model(cm, time_limit=1.5)
    s = make_sample(cm, pushed(cm, index, v), cfg, L, key="t")  # raises when check_sample fails
    assert s.backend == "bnb" and s.usable
    assert s.J_lb <= s.J_ub + 1e-6 * max(1.0, abs(s.J_ub))
    assert abs(s.resim_cost - s.J_ub) <= cfg.check_atol + cfg.check_rtol * abs(s.resim_cost)


def test_bnb_params_reach_its_search():
    """``SampleConfig.params`` are ``bnb.Settings`` fields for bnb (a node limit here)."""
    cm, L = model("cartpole")
    x = pushed(cm, 0, 2.0)
    cfg = SampleConfig(backend="bnb", time_limit=None, gap=1e-9, params=(("node_limit", 1),))
    assert cfg.settings() == {"node_limit": 1}
    s = make_sample(cm, x, cfg, L, key="t")
    assert s.nodes == 1
