import math

import pytest

from contactmip.errors import ContactMipError
from contactmip.outcome import Check, CheckFailed, Outcome, Report, relative_gap


@pytest.mark.parametrize("objective,bound,gap", [
    (10.0, 9.0, 0.1), (10.0, 10.0, 0.0), (1.0, 1.0 - 1e-12, 0.0), (0.0, 0.0, 0.0),
    (-10.0, -11.0, 0.1), (5.0, -math.inf, math.inf), (math.inf, 0.0, math.inf),
    (math.nan, 0.0, math.inf)])
def test_relative_gap_rule(objective, bound, gap):
    assert relative_gap(objective, bound) == pytest.approx(gap)


def test_outcome_rejects_unknown_status_and_reports_gap():
    with pytest.raises(ValueError, match="unknown status 'done'"):
        Outcome(status="done")
    o = Outcome(status="time_limit", objective=4.0, bound=3.0, nodes=7, stats={"t": 1})
    assert o.gap == pytest.approx(0.25)
    s = o.summary()
    assert s["gap"] == pytest.approx(0.25) and s["nodes"] == 7 and "stats" not in s
    assert Outcome(status="infeasible").summary()["objective"] is None


def test_report_ok_failures_lookup_and_require():
    good = Report((Check("a", True, 0.0, 1e-6), Check("b", True)), subject="plan")
    assert good.ok and bool(good) and good.failures == [] and good.require() is good
    bad = Report((Check("a", True), Check("residual", False, 0.3, 1e-6)), subject="plan")
    assert not bad.ok and not bad and bad.failures == ["residual"]
    assert bad["residual"].value == 0.3
    with pytest.raises(KeyError, match="has no check 'c'"):
        bad["c"]
    with pytest.raises(CheckFailed, match="plan failed its re-check: residual: 0.3 > 1e-06"):
        bad.require()
    assert issubclass(CheckFailed, ContactMipError)
    assert bad.to_dict()["checks"][1] == {"name": "residual", "ok": False, "value": 0.3,
                                          "limit": 1e-6, "detail": ""}
    assert Report(()).ok  # nothing to check is vacuously ok
