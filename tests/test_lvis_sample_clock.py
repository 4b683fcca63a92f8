"""SampleConfig.clock and bnb's Settings.clock: 'cpu' makes a time limit count this process's
CPU seconds (SCIP's timing/clocktype 1, bnb's process_time), so samples do not depend on load."""
import threading
import time

import numpy as np
import pytest

from contactmip.errors import InputError
from contactmip.lvis.sample import SampleConfig
from contactmip.mip import ModelError, clock_settings, solve
from contactmip.mip.bnb import Search, Settings
from contactmip.mip.errors import SolveOptionError
from contactmip.mip.model import Model


def test_cpu_clock_sets_scips_clock_type_and_keeps_other_params():
    assert SampleConfig().settings() == {}
    cfg = SampleConfig(clock="cpu", params=(("limits/nodes", 50),))
    assert cfg.settings() == {"params": {"limits/nodes": 50, "timing/clocktype": 1}}
    assert SampleConfig.from_dict(cfg.to_dict()) == cfg


def test_cpu_clock_sets_bnbs_clock():
    cfg = SampleConfig(clock="cpu", backend="bnb")
    assert cfg.settings() == {"clock": "cpu"}
    assert SampleConfig.from_dict(cfg.to_dict()) == cfg
    assert clock_settings("bnb", "wall") == clock_settings("scip", "wall") == {}


@pytest.mark.parametrize("kwargs", [{"clock": "cpu", "backend": "gurobi"}, {"clock": "gpu"}])
def test_bad_clock_is_refused(kwargs):
    with pytest.raises(InputError, match="clock"):
        SampleConfig(**kwargs)


def test_bad_bnb_clock_is_refused():
    with pytest.raises(ModelError, match="clock"):
        Settings(clock="gpu")
    with pytest.raises(SolveOptionError, match="clock"):
        clock_settings("gurobi", "cpu")


def knapsack(n=18, seed=0):
    """A binary MIQP that bnb cannot finish quickly: min |x - t|^2 over many 0/1 columns with
    a knapsack row, so the search is still open when the limits below end it."""
    rng = np.random.default_rng(seed)
    m = Model("clock")
    z = m.add_vars(n, kind="binary", name="z")
    w = rng.uniform(1, 2, n)
    m.add(w @ z <= 0.5 * w.sum())
    m.add_cost_quadform(z - rng.uniform(0.2, 0.8, n), np.diag(rng.uniform(0.5, 1.5, n)))
    return m.compile()


def test_the_search_keeps_its_deadline_on_the_clock_it_was_given(monkeypatch):
    """A frozen "cpu" clock never reaches the deadline, so a 1 ns limit ends the run by its
    node limit; on the wall clock the same limit ends it by time, and a clock that runs a
    second per reading ends it at once too; every way the bound stays proven."""
    import contactmip.mip.bnb.search as search

    std = knapsack()
    frozen = {"t": 0.0}
    monkeypatch.setitem(search.CLOCKS, "cpu", lambda: frozen["t"])
    res = Search(std, Settings(clock="cpu", node_limit=30)).run(1e-9, 1e-12, None)
    assert res.nodes >= 30 and "nodes" in res.message
    wall = Search(std, Settings(node_limit=30)).run(1e-9, 1e-12, None)
    assert wall.nodes < 30 and "time" in wall.message

    def racing():
        frozen["t"] += 1.0
        return frozen["t"]

    monkeypatch.setitem(search.CLOCKS, "cpu", racing)
    fast = Search(std, Settings(clock="cpu", node_limit=30)).run(0.5, 1e-12, None)
    assert fast.nodes < 30 and "time" in fast.message
    exact = solve(std, "bnb", gap=1e-9)
    for r in (res, wall, fast):
        assert r.bound <= exact.objective + 1e-9


def test_a_cpu_limited_solve_is_checked_and_says_its_clock():
    r = solve(knapsack(), "bnb", time_limit=0.2, gap=1e-9, settings={"clock": "cpu"})
    assert r.settings["clock"] == "cpu" and r.check().ok
    assert r.status in ("time_limit", "optimal")
