"""solve(): bad options rejected before any work, the default back-end per problem class (files
included), and Result.check() comparing the back-end's claimed cost with the recomputed one."""
import math

import numpy as np
import pytest

from contactmip.errors import ContactMipError
from contactmip.mip import Model
from contactmip.mip.errors import SolveOptionError, UnknownBackendError
from contactmip.mip.io import read_model, write_model
from contactmip.mip.solve import default_backend, problem_class, solve


def small_miqp(problem_class="generic"):
    m = Model("small", problem_class=problem_class)
    x = m.add_vars(3, lb=-2, ub=2, name="x")
    z = m.add_vars(3, kind="binary", name="z")
    m.implies(z, x >= 0.5)
    m.add(z.sum() >= 1)
    m.add_cost_squares(x - np.array([0.2, -0.4, 1.0]))
    return m, x, z


BAD = [  # (keyword arguments, error class, words the message must contain)
    ({"gap": math.nan}, SolveOptionError, "gap"),
    ({"gap": -0.01}, SolveOptionError, "gap"),
    ({"gap": math.inf}, SolveOptionError, "gap"),
    ({"gap": "1%"}, SolveOptionError, "gap"),
    ({"gap": True}, SolveOptionError, "gap"),
    ({"time_limit": 0}, SolveOptionError, "time_limit"),
    ({"time_limit": -1.0}, SolveOptionError, "time_limit"),
    ({"time_limit": math.nan}, SolveOptionError, "time_limit"),
    ({"time_limit": "10"}, SolveOptionError, "time_limit"),
    ({"threads": 0}, SolveOptionError, "threads"),
    ({"threads": -2}, SolveOptionError, "threads"),
    ({"threads": 1.5}, SolveOptionError, "threads"),
    ({"backend": "foo"}, UnknownBackendError, "foo"),
    ({"backend": "SCIP"}, UnknownBackendError, "SCIP"),
    ({"tighten": "yes"}, SolveOptionError, "tighten"),
    ({"settings": ["a"]}, SolveOptionError, "settings"),
]


@pytest.mark.parametrize("kwargs, error, words", BAD)
def test_bad_options_raise_typed_errors_before_any_work(kwargs, error, words, monkeypatch):
    m, _, _ = small_miqp()

    def no_work(*args, **kw):
        raise AssertionError("the model was compiled before the options were checked")
    monkeypatch.setattr(Model, "compile", no_work)
    backend = kwargs.pop("backend", None)
    with pytest.raises(error) as info:
        solve(m, backend, **kwargs)
    assert isinstance(info.value, ContactMipError) and isinstance(info.value, ValueError)
    assert words in str(info.value)


def test_other_bad_inputs():
    m, _, _ = small_miqp()
    with pytest.raises(SolveOptionError, match="Model or a StandardForm"):
        solve("model.lp")
    with pytest.raises(SolveOptionError, match="tighten"):   # a compiled model cannot be
        solve(m.compile(), "scip", tighten="lp")              # tightened before its big-M


def test_infinite_time_limit_means_none():
    m, _, _ = small_miqp()
    r = solve(m, "bnb", time_limit=math.inf)
    assert r.status == "optimal" and r.check().ok


def test_default_backend_by_class_and_structure(tmp_path):
    m, _, _ = small_miqp()
    path = tmp_path / "small.lp"
    write_model(m.compile(), path)
    std = read_model(path)
    assert problem_class(std) == "miqp" and default_backend(std) == "bnb"
    r = solve(std, gap=1e-6)
    assert r.backend == "bnb" and r.status == "optimal" and r.check().ok
    assert r.settings["problem_class"] == "miqp"
    ref = solve(std, "scip", gap=1e-6)
    assert abs(r.objective - ref.objective) <= 1e-5 * max(1, abs(ref.objective))
    # classes a builder names keep their own default; cones go to SCIP
    for cls in ("contact", "footstep", "uav"):
        assert default_backend(small_miqp(cls)[0].compile()) == "scip"
    c, x, _ = small_miqp()
    c.add_soc(1.5, x[:2])
    assert problem_class(c.compile()) == "conic" and default_backend(c.compile()) == "scip"
    lin = Model()
    y = lin.add_vars(2, lb=0, ub=1, kind="binary")
    lin.add_cost_linear(-y.sum())
    assert problem_class(lin.compile()) == "generic"      # a MILP: no quadratic cost


def test_default_falls_back_when_bnb_refuses():
    """A quadratic cost that is not strictly convex on the columns it touches: bnb refuses it
    (it needs P_QQ positive definite), so the default for its class hands it to SCIP."""
    m = Model()
    x = m.add_vars(2, lb=-1, ub=1)
    z = m.add_vars(1, kind="binary")
    m.implies(z, x[0] >= 0.5)
    m.add(z.sum() == 1)
    m.add_cost_squares(x[0] + x[1] - 0.3)
    r = solve(m)
    assert r.backend == "scip" and r.status == "optimal"
    assert "bnb" in r.stats["default_refused"]


def test_check_compares_the_back_ends_claim(monkeypatch):
    """solve() reports the recomputed cost and keeps the back-end's claim beside it; check()
    flags a claim that does not match."""
    import contactmip.mip.backends.bnb as bnb_backend

    m, _, _ = small_miqp()
    honest = solve(m, "bnb", gap=1e-6)
    assert honest.backend_objective == pytest.approx(honest.objective, rel=1e-9)
    assert honest.check()["objective_matches"].ok
    real = bnb_backend.solve

    def lying(std, **kw):
        r = real(std, **kw)
        r.objective -= 0.5
        return r
    monkeypatch.setattr(bnb_backend, "solve", lying)
    r = solve(m, "bnb", gap=1e-6)
    assert r.objective == pytest.approx(honest.objective, rel=1e-9)   # the true cost
    assert r.backend_objective == pytest.approx(honest.objective - 0.5, rel=1e-9)
    check = r.check()
    assert not check["objective_matches"].ok and not check.ok
    assert check.failures == ["objective_matches"]
    assert check["objective_matches"].value == pytest.approx(0.5, rel=1e-6)


def test_highs_checks_run_after_another_highs_in_the_process(monkeypatch):
    """HiGHS refuses to run an instance whose "threads" option differs from the scheduler the
    process's first HiGHS run started: LP bound tightening and bnb's HiGHS second opinion must
    work whatever ran before them (a default-threads HiGHS here)."""
    import highspy

    from contactmip.mip.bnb import nodeqp
    from contactmip.mip.bnb.nodeqp import NodeSolver

    monkeypatch.setattr(nodeqp, "QP_METHODS", ("highs",))  # HiGHS's QP solver, not Clarabel
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = 1, 0
    lp.col_cost_, lp.col_lower_, lp.col_upper_ = np.ones(1), np.zeros(1), np.ones(1)
    h.passModel(lp)
    assert h.run() == highspy.HighsStatus.kOk
    m = Model()
    x = m.add_vars(1, lb=-100, ub=100)
    y = m.add_vars(1, lb=-10, ub=10)
    z = m.add_vars(1, kind="binary")
    m.add(x + y <= 1)
    m.add(x - y <= 1)
    m.implies(z, x <= 0)
    m.add_cost_squares(x - 3)
    assert m.compile("lp").bigm.M[0] == pytest.approx(1, abs=1e-5)   # x <= 1 by LP
    std = m.compile()
    ns = NodeSolver(std)
    sol = ns.second_opinion(std.lb, std.ub)
    assert sol.status == "optimal" and sol.method == "highs-qp"
    assert sol.x[0] == pytest.approx(1, abs=1e-6)      # x as close to 3 as x <= 1 allows
