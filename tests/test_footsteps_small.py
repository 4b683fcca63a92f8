"""Issue #6 (small, receding-horizon plans): the faster path keeps the model and the optimum.

- the region rows of eq. 2.1, now written as triplets in one pass, equal the sparse products
  per region they replace, row for row;
- the SCIP footstep preset (separating off, fast heuristics, inference branching) and the
  default start without the rounding heuristic reach the optimum that enumeration and the
  earlier settings reach; ``verify()`` passes.
"""
import numpy as np
import pytest
import scipy.sparse as sp

from contactmip.footsteps import FormulationOptions, build_model, plan_footsteps, random_stepping_stones
from contactmip.footsteps.receding import receding_horizon
from contactmip.mip.backends.scip import PRESETS
from test_footsteps_planner import enumerate_optimum, tiny_problem

# the library before issue #6: the rounding warm start and the earlier SCIP footstep preset
BEFORE = {"warm_start": "heuristic",
          "settings": {"separating": "fast", "heuristics": "default", "params": {}}}


def _region_rows_by_products(fm):
    """Eq. 2.1 the way build_model wrote it before: one kron product per region."""
    pb, H_ub = fm.problem, fm.model.ub[fm.H.idx]
    free = fm.f[2:]
    rows, z = [], []
    for r, region in enumerate(pb.regions):
        ks = np.flatnonzero(H_ub[r] > 0)
        if not ks.size:
            continue
        A = sp.kron(sp.identity(ks.size), region.A, format="csr")
        rows.append(A @ free[ks][:, [0, 1, 3]] <= np.tile(region.b, ks.size))
        z.append(np.repeat(fm.H.idx[r, ks], region.b.size))
        Nn = sp.kron(sp.identity(ks.size), region.normal[None, :], format="csr")
        rows.append(Nn @ free[ks, :3] == float(region.normal @ region.point))
        z.append(fm.H.idx[r, ks])
    return rows, np.concatenate(z)


@pytest.mark.parametrize("n_steps,seed", [(2, 0), (4, 3), (6, 5)])
def test_region_rows_equal_the_per_region_products(n_steps, seed):
    pb = random_stepping_stones(np.random.default_rng(seed), n_steps=n_steps)
    for opts in (FormulationOptions(), FormulationOptions(tight_bounds=False)):
        fm = build_model(pb, opts)
        imp = next(i for i in fm.model._implications if i.name == "region")
        ref, z = _region_rows_by_products(fm)
        width = fm.model.n
        A_ref = sp.vstack([c.expr.widened(width) for c in ref]).tocsr()
        assert np.array_equal(imp.z, z)
        assert abs(imp.expr.widened(width) - A_ref).max() == 0
        assert np.array_equal(imp.lo, np.concatenate([c.lo for c in ref]))
        assert np.array_equal(imp.hi, np.concatenate([c.hi for c in ref]))


def test_footstep_preset_is_the_measured_one():
    p = PRESETS["footstep"]
    assert p["separating"] == "off" and p["heuristics"] == "fast"
    assert p["params"]["branching/inference/priority"] > 0


def test_default_start_for_scip_skips_the_rounding_heuristic():
    pb = tiny_problem(n_steps=2)
    plan = plan_footsteps(pb, gap=1e-6)
    assert "heuristic_time" not in plan.stats
    assert plan_footsteps(pb, gap=1e-6, warm_start="heuristic").stats["heuristic_time"] > 0


@pytest.mark.parametrize("sectors", ["separate", "shared"])
def test_faster_defaults_match_enumeration(sectors):
    pb = tiny_problem()
    opts = FormulationOptions(sectors=sectors)
    best, _ = enumerate_optimum(build_model(pb, opts))
    for kw in ({}, BEFORE):
        plan = plan_footsteps(pb, gap=1e-6, options=opts, **kw)
        assert plan.verify().ok, plan.verify().failures
        assert plan.objective == pytest.approx(best, rel=1e-4, abs=1e-6)
        assert plan.bound <= best + 1e-4 * abs(best)


@pytest.mark.parametrize("n_steps", [2, 4, 6])
def test_faster_defaults_keep_the_optimum_of_the_earlier_settings(n_steps):
    pb = random_stepping_stones(np.random.default_rng(2), n_steps=n_steps)
    gap = 1e-3
    new = plan_footsteps(pb, gap=gap, time_limit=60)
    old = plan_footsteps(pb, gap=gap, time_limit=60, **BEFORE)
    for plan in (new, old):
        assert plan.status == "optimal" and plan.gap <= gap
        assert plan.verify().ok, plan.verify().failures
    lb = max(new.bound, old.bound)
    assert new.objective <= lb * (1 + gap) + 1e-6
    assert old.objective <= lb * (1 + gap) + 1e-6


def test_receding_horizon_start_is_passed_to_the_planner():
    pb = random_stepping_stones(np.random.default_rng(0), n_steps=2)
    res = receding_horizon(pb, horizon=2, execute=2, max_replans=1, shift=False,
                           start="heuristic", gap=1e-2)
    assert res.verify().ok
    assert res.solves and res.solves[0]["from"] == "heuristic"
