"""lvis.restrict: a restriction's point is feasible for the full MIQP, never the bound; samples made
with restrictions still pass their interval checks; an infeasible restriction falls back."""
from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np
import pytest

from contactmip.contact import CartPoleConfig, cartpole, lqr
from contactmip.errors import InputError
from contactmip.lvis.restrict import columns_for, restriction, solve_restricted
from contactmip.lvis.sample import SampleConfig, make_sample
from contactmip.lvis.trajopt import build_trajopt
from contactmip.mip import solve


@lru_cache(maxsize=2)
def model(frictionless: bool):
    cm = cartpole(CartPoleConfig.frictionless() if frictionless else CartPoleConfig())
    return cm, lqr(cm)


def trajopt(x0, N=3, frictionless=True):
    cm, L = model(frictionless)
    to = build_trajopt(cm, np.array(x0, float), N=N, lqr_ctrl=L)
    _, ws, _, _ = to.best_warm_start({"lqr": L})
    return to, to.model.compile(), ws


def rollout_cost(x0, N=3) -> float:
    cm, L = model(True)
    return build_trajopt(cm, np.array(x0, float), N=N, lqr_ctrl=L).best_warm_start({"lqr": L})[2]


def feasible(std, x, tol=1e-5) -> bool:
    """Rows, bounds and integrality of the full model, recomputed here from its arrays."""
    Ax = std.A @ x
    return bool((Ax >= std.lo - tol * (1 + np.abs(std.lo))).all()
                and (Ax <= std.hi + tol * (1 + np.abs(std.hi))).all()
                and (x >= std.lb - tol).all() and (x <= std.ub + tol).all()
                and np.allclose(x[std.integer], np.round(x[std.integer]), atol=tol))


def brute_force_optimum(std) -> float:
    """min over every binary assignment of the convex QP left (each solved to a 1e-9 gap)."""
    ints = np.flatnonzero(std.integer)
    best = np.inf
    for bits in itertools.product((0.0, 1.0), repeat=ints.size):
        r = solve(restriction(std, ints, np.array(bits)), "scip", gap=1e-9)
        if r.x is not None:
            best = min(best, r.objective)
    return best


# near the middle (walls far), close to the right wall, and moving hard towards it
STATES = [(0.0, 0.05, 0.5, -0.3), (0.9, 0.1, 2.0, 1.0), (-0.6, -0.2, -4.0, -2.0)]


@pytest.mark.parametrize("x0", STATES)
@pytest.mark.parametrize("name", ["modes", "far+limits", "far"])
def test_restricted_point_is_feasible_for_the_full_model(x0, name):
    to, std, ws = trajopt(x0)
    fixed = columns_for(to, name, 0.05, ws)
    assert fixed is not None
    cols, vals = fixed
    rs = restriction(std, cols, vals)
    assert rs.m == std.m and (rs.A != std.A).nnz == 0  # every row kept
    r = solve(rs, "bnb", gap=1e-6, warm_start=ws)
    assert r.x is not None or name != "modes"  # the rollout is a point of its own modes
    if r.x is None:
        assert r.status == "infeasible"
        return
    assert np.array_equal(r.x[cols], vals)
    assert feasible(std, r.x)
    if name == "modes":  # the rollout itself is a feasible point of its own mode sequence
        assert r.objective <= rollout_cost(x0) * (1 + 1e-6) + 1e-9
    assert abs(std.objective(r.x) - r.objective) <= 1e-6 * max(1, abs(r.objective))


@pytest.mark.parametrize("x0", STATES)
def test_bound_comes_from_the_full_search_only(x0):
    to, std, ws = trajopt(x0, N=2)
    opt = brute_force_optimum(std)
    # the full search stopped after its root: its bound may be weak, the restrictions' points
    # are then better than its own incumbent, and still the bound must not exceed J*
    res, attempts = solve_restricted(std, to, "scip", 2.0, 0.0, warm_start=ws,
                                     settings={"params": {"limits/nodes": 1}})
    assert attempts
    assert res.bound <= opt + 1e-6 * max(1, abs(opt))
    assert res.objective >= opt - 1e-6 * max(1, abs(opt))
    assert feasible(std, res.x) and res.check(tol=1e-5).ok
    found = [a.objective for a in attempts if np.isfinite(a.objective)]
    if found:
        assert res.objective <= min(found) + 1e-9


def test_infeasible_restriction_falls_back_to_the_full_search():
    # pole tip 0.2 m from the right wall at 8 m/s: no input stops it within one step, so with
    # every contact forced to no force (clearance -1: all "far") the restriction is infeasible
    to, std, ws = trajopt((1.3, 0.0, 8.0, 0.0), N=3)
    cols, vals = columns_for(to, "far", -1.0, ws)
    assert solve(restriction(std, cols, vals), "scip").status == "infeasible"
    res, attempts = solve_restricted(std, to, "scip", 5.0, 1e-4, warm_start=ws,
                                     restrictions=("far",), clearance=-1.0)
    assert [a.status for a in attempts] == ["infeasible"] and attempts[0].objective == np.inf
    assert res.stats["incumbent_from"] == "search"
    assert res.x is not None and feasible(std, res.x)
    assert res.bound <= res.objective + 1e-6 * max(1, abs(res.objective))


@pytest.mark.parametrize("x0", [(0.0, 0.05, 0.5, -0.3), (0.9, 0.1, 2.0, 1.0)])
def test_sample_with_restrictions_passes_interval_checks(x0):
    cm, L = model(False)
    cfg = SampleConfig(time_limit=2.0, N=5, restrict="all")
    s = make_sample(cm, np.array(x0), cfg, L, key="t")  # raises when check_sample fails
    assert s.J_lb <= s.J_ub + 1e-6 * max(1, abs(s.J_ub))
    assert np.isfinite(s.J_ub) and abs(s.resim_cost - s.J_ub) <= 1e-3 + 1e-3 * abs(s.J_ub)


@pytest.mark.parametrize("bad", [{"restrict": "some"}, {"restrict_share": 1.0},
                                 {"restrict_share": 0}, {"restrict_clearance": -0.1},
                                 {"restrict_backend": "cplex"}])
def test_bad_restrict_config_is_refused(bad):
    with pytest.raises(InputError):
        SampleConfig(**bad)


def test_config_without_restrictions_keeps_its_old_dict():
    d = SampleConfig().to_dict()
    assert not any(k.startswith("restrict") for k in d)
    assert SampleConfig.from_dict(SampleConfig(restrict="far").to_dict()).restrict == "far"
