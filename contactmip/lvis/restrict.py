"""Restrictions of eq. 5.4 as primal heuristics: cheaper MIQPs whose solutions are feasible for it.

A restriction fixes some binaries of the MIQP through their column bounds and keeps every row,
so each of its feasible points is a feasible point of the full MIQP (re-checked against the full
model with ``Result.check`` before it is used); its cost is an upper bound on ``J*`` and nothing
else. Fixing a contact to *no force* (eq. 5.5) sets, at every step, ``z = 0`` on its normal
force and friction pairs (``c_n = beta = 0``, gap free) and ``z = 1`` on its sliding-speed pair
(``mu c_n - sum beta = 0`` holds, ``lambda >= |t' v|`` free), so the point may move freely off
the surface; a joint-limit pair with ``z = 0`` has no limit force. Restrictions (thesis 5.3.2
motivates them: most contacts of a short horizon stay open):

- ``modes``: every binary at the warm start's value (the rollout's contact modes, thesis
  5.3.2), a convex QP that re-optimises the inputs along that mode sequence;
- ``far+limits``: every *far* contact and every joint-limit pair at no force; a contact is far
  when its gap at ``x0`` stays above ``clearance`` after falling freely from rest for the
  horizon, ``phi0 + (N h)^2 n'g / 2 > clearance`` (a wall's normal is level: its gap alone; a
  floor under an airborne foot is not far);
- ``far``: only those contacts.

:func:`solve_restricted` runs them in that order for a ``share`` of the time limit (each by
``heuristic_backend``; bnb's node QPs solve these small restrictions far faster than SCIP), then
the full search for the rest with the best point found as its warm start. The bound is the full
search's.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from contactmip.mip import Result, StandardForm, clock_settings, solve
from contactmip.outcome import relative_gap

from .trajopt import TrajOpt

RESTRICTIONS = ("modes", "far+limits", "far")
CHECK_TOL = 1e-5  # worst row / bound / integrality residual a restriction's point may have


@dataclass
class Attempt:
    """One restriction's solve: its status, time and the cost of its point (inf: none usable)."""

    name: str
    fixed: int  # binaries fixed
    status: str
    time: float
    objective: float


def no_force_columns(to: TrajOpt, contacts, limits: bool) -> tuple[np.ndarray, np.ndarray]:
    """Binary columns and values that put the ``contacts`` (indices into the model's contact
    list) and, with ``limits``, every joint-limit pair at no force at every step (module doc)."""
    cm, names = to.contact_model, to.horizon.lcs.pair_names
    chosen = {cm.contacts[i].name for i in contacts}
    value = {}
    for j, pair in enumerate(names):
        kind, _, rest = pair.partition("[")
        target = rest[:-1]
        if kind in ("jlo", "jhi") and limits:
            value[j] = 0.0
        elif target in chosen:
            value[j] = 1.0 if kind == "lam" else 0.0
    cols = list(value)
    z = to.horizon.z.idx  # (N, nf)
    return z[:, cols].reshape(-1), np.tile([value[j] for j in cols], to.horizon.N)


def far_contacts(to: TrajOpt, clearance: float) -> np.ndarray:
    """Contacts whose gap stays above ``clearance`` (m) after a free fall over the horizon
    (module doc)."""
    cm, r = to.contact_model, to.contact_model.robot
    nrm = np.array([c.surface.normal for c in cm.contacts]).reshape(-1, 2)
    g = nrm @ np.asarray(r.model.gravity.linear)[r.axes]
    t = cm.dt * to.horizon.N
    return np.flatnonzero(cm.gaps(to.x0) + 0.5 * t * t * np.minimum(g, 0.0) > clearance)


def restriction(std: StandardForm, cols: np.ndarray, vals: np.ndarray) -> StandardForm:
    """``std`` with the given integer columns fixed by their bounds (every row kept)."""
    lb, ub = std.lb.copy(), std.ub.copy()
    lb[cols] = ub[cols] = vals
    return replace(std, lb=lb, ub=ub)


def full_cost(std: StandardForm, x: np.ndarray, tol: float = CHECK_TOL) -> float:
    """The cost of ``x`` if it is feasible for the full model ``std`` (``Result.check``), else
    inf."""
    r = Result(status="time_limit", x=np.asarray(x, float), objective=std.objective(x),
               bound=-np.inf, time=0.0, nodes=0, backend="check", std=std)
    return r.objective if r.check(tol).ok else np.inf


def columns_for(to: TrajOpt, name: str, clearance: float, warm_start=None):
    """The binary columns and values restriction ``name`` fixes (None: it does not apply)."""
    if name not in RESTRICTIONS:
        raise ValueError(f"unknown restriction {name!r}; choose from {RESTRICTIONS}")
    if name == "modes":
        z = to.horizon.z
        if isinstance(warm_start, dict) and z in warm_start:
            return z.idx.reshape(-1), np.asarray(warm_start[z], float).reshape(-1)
        if isinstance(warm_start, np.ndarray):
            return z.idx.reshape(-1), np.round(warm_start[z.idx.reshape(-1)])
        return None
    return no_force_columns(to, far_contacts(to, clearance), limits=name == "far+limits")


class _Clock:
    """Seconds since creation on the clock the time limit counts (wall or process CPU)."""

    def __init__(self, kind: str):
        self.now = time.process_time if kind == "cpu" else time.perf_counter
        self.t0 = self.now()

    def __call__(self) -> float:
        return self.now() - self.t0


def solve_restricted(std: StandardForm, to: TrajOpt, backend: str, time_limit: float | None,
                     gap: float, warm_start=None, settings: dict | None = None,
                     threads: int = 1, restrictions=RESTRICTIONS, share: float = 0.25,
                     clearance: float = 0.05, clock: str = "wall",
                     heuristic_backend: str = "bnb") -> tuple[Result, list[Attempt]]:
    """The restrictions (module doc) for ``share`` of ``time_limit``, then the full search for
    the rest, warm-started by the cheapest point so far (the given ``warm_start`` included). The
    returned result carries the full search's bound and status, and the cheapest point any
    solve found that passes the full model's check (``stats["incumbent_from"]`` names its
    source). A restriction's time limit is the budget left on ``clock``, given to
    ``heuristic_backend`` as its own limit on the same clock."""
    elapsed, wall = _Clock(clock), _Clock("wall")
    budget = None if time_limit is None else share * time_limit
    best_x, best_cost, source, attempts = None, np.inf, "search", []
    for name in restrictions:
        left = None if budget is None else budget - elapsed()
        if left is not None and left <= 0.01 * time_limit:
            break
        fixed = columns_for(to, name, clearance, warm_start)
        if fixed is None:
            continue
        cols, vals = fixed
        t0 = elapsed()
        r = solve(restriction(std, cols, vals), heuristic_backend, time_limit=left, gap=gap,
                  warm_start=warm_start if best_x is None else best_x, threads=threads,
                  settings=settings if heuristic_backend == backend
                  else clock_settings(heuristic_backend, clock))
        cost = np.inf if r.x is None else full_cost(std, r.x)
        attempts.append(Attempt(name, int(cols.size), r.status, elapsed() - t0, float(cost)))
        if cost < best_cost:
            best_x, best_cost, source = r.x, cost, f"restrict:{name}"
    left = None if time_limit is None else max(time_limit - elapsed(), 0.05 * time_limit)
    full = solve(std, backend, time_limit=left, gap=gap,
                 warm_start=warm_start if best_x is None else best_x, threads=threads,
                 settings=settings)
    full.stats["restrictions"] = [a.__dict__ for a in attempts]
    full.stats["incumbent_from"] = "search"
    kept = full.x is not None and full.objective >= best_cost - 1e-9 * max(1.0, abs(best_cost))
    if best_x is not None and kept:  # the search found nothing better than the restriction
        full.stats["incumbent_from"] = source
    if best_x is not None and (full.x is None or best_cost < full.objective):
        status = full.status
        if status in ("time_limit", "error") and full.bound <= best_cost:
            status = "optimal" if relative_gap(best_cost, full.bound) <= gap else "time_limit"
        full = replace(full, status=status, x=best_x, objective=best_cost,
                       backend_objective=best_cost, std=std,
                       message=f"{full.message}; incumbent from {source}")
        full.stats["incumbent_from"] = source
    full.time = wall()
    return full, attempts
