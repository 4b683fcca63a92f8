"""What every solver-backed result shares: one status vocabulary, one gap rule, one check report.

A mixed-integer solve proves two numbers: ``objective``, the cost of an incumbent (an upper
bound on the optimum), and ``bound``, a lower bound on it (thesis 5.3.1: the interval
``[J_lb, J_ub]`` of one sample). Every result that carries them derives from :class:`Outcome`;
every ``verify()`` / ``check()`` returns a :class:`Report`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from contactmip.errors import ContactMipError, InputError

STATUSES = (
    "optimal",     # the requested gap is proven
    "time_limit",  # stopped by a limit (time or nodes) before the gap was proven
    "stalled",     # stopped because no further progress was possible (a cut loop that repeats)
    "infeasible",  # proven to have no feasible point
    "unbounded",   # the cost is unbounded below
    "error",       # the solver failed; ``message`` says how
)


def relative_gap(objective: float, bound: float) -> float:
    """``(objective - bound) / |objective|`` as Gurobi reports it: 0 when the two meet (to 1e-9
    relative), infinite when either is not finite."""
    if not (math.isfinite(objective) and math.isfinite(bound)):
        return math.inf
    diff = objective - bound
    if diff <= 1e-9 * max(1.0, abs(objective)):
        return 0.0
    return diff / max(abs(objective), 1e-10)


def _number(v):
    return None if v is None or not math.isfinite(v) else float(v)


@dataclass(kw_only=True)
class Outcome:
    """A solver's account: status, the incumbent's cost and the proven bound, effort spent.

    ``stats`` holds what the run measured (counts, timings); inputs (settings, options) are the
    subclass's own fields, never mixed in here.
    """

    status: str
    objective: float = math.inf
    bound: float = -math.inf
    time: float = 0.0
    nodes: int = 0
    message: str = ""
    stats: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise InputError(f"unknown status {self.status!r}; one of {', '.join(STATUSES)}")

    @property
    def gap(self) -> float:
        return relative_gap(self.objective, self.bound)

    def summary(self) -> dict:
        """The JSON-ready common part: status, objective, bound, gap, time, nodes, message."""
        return {"status": self.status, "objective": _number(self.objective),
                "bound": _number(self.bound), "gap": _number(self.gap),
                "time": round(float(self.time), 6), "nodes": int(self.nodes),
                "message": self.message}


@dataclass(frozen=True)
class Check:
    """One independent re-check: ``value`` measured against ``limit`` (a tolerance, usually)."""

    name: str
    ok: bool
    value: float | None = None
    limit: float | None = None
    detail: str = ""

    def to_dict(self) -> dict:
        return {"name": self.name, "ok": bool(self.ok), "value": self.value,
                "limit": self.limit, "detail": self.detail}


class CheckFailed(ContactMipError, RuntimeError):
    """A result failed its independent re-check; the message names the checks that failed."""


@dataclass(frozen=True)
class Report:
    """The checks a ``verify()`` ran; ``ok`` when every one passed. ``bool(report)`` is ``ok``."""

    checks: tuple[Check, ...]
    subject: str = ""

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    @property
    def failures(self) -> list[str]:
        return [c.name for c in self.checks if not c.ok]

    def __bool__(self) -> bool:
        return self.ok

    def __getitem__(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"{self.subject or 'report'} has no check {name!r}; "
                       f"it has {', '.join(c.name for c in self.checks)}")

    def require(self) -> "Report":
        """Return self if ok, else raise :class:`CheckFailed` naming every failed check."""
        if not self.ok:
            bad = "; ".join(f"{c.name}: {c.value!r} > {c.limit!r}" if c.limit is not None
                            else f"{c.name}{': ' + c.detail if c.detail else ''}"
                            for c in self.checks if not c.ok)
            raise CheckFailed(f"{self.subject or 'result'} failed its re-check: {bad}")
        return self

    def to_dict(self) -> dict:
        return {"ok": self.ok, "subject": self.subject,
                "checks": [c.to_dict() for c in self.checks]}
