"""Interval samples of the cost-to-go (thesis 5.3.2): one partially solved MIQP of eq. 5.4.

From a state ``x0``: build eq. 5.4 (:func:`~.trajopt.build_trajopt`), warm-start it with the
cheaper of the LQR and the learned controller simulated ``N`` steps on the optimiser's own
linear model (:func:`warm_start`; in a DAgger rollout also the previous state's plan one step
on, :class:`ShiftedPlan`), solve until the time limit (3 s) or the gap (1 %), and keep
``x0``, the first input, ``J_lb`` (proven bound), ``J_ub`` (incumbent), the gap and how it was
obtained. With ``SampleConfig.restrict`` set, restrictions of the same MIQP first look for a
cheaper incumbent for a share of the time limit (:mod:`.restrict`); the bound is always the
full search's. ``SampleConfig.for_model`` gives the back-end and restrictions measured best for a
contact model (:data:`MODEL_DEFAULTS`); ``SampleConfig()`` stays LearningMPC.jl's.

Every sample is checked (:func:`check_sample`): ``J_lb <= J_ub``, and ``J_ub`` equals the cost
of the incumbent's inputs re-simulated open loop on the same linear model (Lemke steps, not the
solver's values) or, where a step's LCP has several solutions and Lemke follows another, the
cost of the incumbent's own trajectory checked step by step against the LCPs
(:func:`lcs_trajectory_cost`). A failure raises :class:`SampleCheckError`: it is a bug, never data.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Callable

import numpy as np

from contactmip.contact import ContactError, ContactModel, LCPFailure, params
from contactmip.contact.horizon import BOUNDS
from contactmip.contact.lqr import LQR
from contactmip.errors import InputError
from contactmip.mip import BACKENDS, clock_settings, solve
from contactmip.mip.model import TIGHTEN
from contactmip.outcome import Check, Report

from .errors import SampleCheckError
from .restrict import RESTRICTIONS, solve_restricted
from .trajopt import TrajOpt, build_trajopt

RESTRICT = {"none": (), "all": RESTRICTIONS, **{name: (name,) for name in RESTRICTIONS}}


@dataclass(frozen=True)
class SampleConfig:
    """How one sample is solved; defaults are LearningMPC.jl's (thesis 5.3.2, 5.4.1)."""

    time_limit: float | None = 3.0  # s, the original's offline limit
    clock: str = "wall"  # "cpu": time_limit counts the solver's CPU seconds (SCIP or bnb)
    gap: float = 0.01  # relative MIP gap at which the solve stops (1 %)
    backend: str = "scip"  # any contactmip.mip back-end
    N: int | None = None  # horizon; None: the model's (cart-pole 20)
    threads: int = 1  # one thread per sample: samples run in parallel instead
    tighten: str = "none"  # bound tightening of the model (mip.model.TIGHTEN)
    params: tuple = ()  # extra back-end parameters as (name, value) pairs (bnb: Settings fields)
    check_rtol: float = 1e-3  # J_ub vs re-simulated cost, relative
    check_atol: float = 1e-3  # ... and absolute
    restrict: str = "none"  # restrictions tried first: none, all, or one of restrict.RESTRICTIONS
    restrict_share: float = 0.25  # share of time_limit the restrictions may use
    restrict_clearance: float = 0.05  # m; a contact with a larger gap at x0 is "far"
    restrict_backend: str = "bnb"  # back-end of the restrictions (the bound is backend's)
    bounds: str = "box"  # the horizon's variable bounds: contact.add_horizon's "box" or "reach"

    def __post_init__(self):
        if self.clock not in ("wall", "cpu"):
            raise InputError(f"clock must be 'wall' or 'cpu', not {self.clock!r}")
        if self.clock == "cpu" and self.backend not in ("scip", "bnb"):
            raise InputError(f"clock 'cpu' needs the scip or bnb back-end; {self.backend!r} "
                             f"limits wall-clock time only")
        if self.time_limit is not None and not (is_number(self.time_limit) and self.time_limit > 0):
            raise InputError(f"sample time limit must be None or a number > 0 s, not "
                             f"{self.time_limit!r}")
        if not (is_number(self.gap) and 0 <= self.gap < 1):
            raise InputError(f"sample gap must be a relative gap in [0, 1), not {self.gap!r}")
        if self.backend not in BACKENDS and self.backend != "default":
            raise InputError(f"unknown back-end {self.backend!r}; choose from "
                             f"{sorted(BACKENDS)}")
        for name in ("N", "threads"):
            v = getattr(self, name)
            if not (v is None and name == "N") and not (is_int(v) and v >= 1):
                raise InputError(f"sample {name} must be an integer >= 1, not {v!r}")
        if self.tighten not in TIGHTEN:
            raise InputError(f"tighten must be one of {', '.join(TIGHTEN)}, not {self.tighten!r}")
        if not all(is_number(t) and t >= 0 for t in (self.check_rtol, self.check_atol)):
            raise InputError("sample check tolerances must be numbers >= 0")
        if self.restrict_backend not in BACKENDS:
            raise InputError(f"unknown restrict_backend {self.restrict_backend!r}; choose from "
                             f"{sorted(BACKENDS)}")
        if self.bounds not in BOUNDS:
            raise InputError(f"bounds must be one of {', '.join(BOUNDS)}, not {self.bounds!r}")
        if self.restrict not in RESTRICT:
            raise InputError(f"restrict must be one of {sorted(RESTRICT)}, not {self.restrict!r}")
        if not (is_number(self.restrict_share) and 0 < self.restrict_share < 1):
            raise InputError(f"restrict_share must be in (0, 1), not {self.restrict_share!r}")
        if not (is_number(self.restrict_clearance) and self.restrict_clearance >= 0):
            raise InputError(f"restrict_clearance must be a number >= 0 m, not "
                             f"{self.restrict_clearance!r}")

    def settings(self) -> dict:
        """The back-end's settings: the clock's, then ``params`` (bnb: ``Settings`` fields)."""
        s = clock_settings(self.backend, self.clock)
        if self.backend == "bnb":
            return {**s, **dict(self.params)}
        params = {**s.pop("params", {}), **dict(self.params)}
        return {**s, "params": params} if params else s

    def to_dict(self) -> dict:
        d = asdict(self)
        d["params"] = [list(p) for p in self.params]
        if self.restrict == "none":  # written only when used: runs made before them stay equal
            for k in ("restrict", "restrict_share", "restrict_clearance", "restrict_backend"):
                del d[k]
        if self.bounds == "box":  # likewise
            del d["bounds"]
        return d

    @classmethod
    def for_model(cls, cm: ContactModel, **overrides) -> "SampleConfig":
        """The measured defaults for ``cm`` (the first row of :data:`MODEL_DEFAULTS` whose test
        holds; none: the class defaults), then ``overrides``; another back-end than the row's
        keeps the class's box bounds."""
        unknown = sorted(set(overrides) - {f.name for f in fields(cls)})
        if unknown:
            raise InputError(f"unknown sample config fields {unknown}")
        row = dict(next((d for _, test, d in MODEL_DEFAULTS if test(cm)), {}))
        if overrides.get("backend", row.get("backend")) != row.get("backend"):
            row.pop("bounds", None)  # measured for the row's back-end only (SCIP's got worse)
        return cls(**{**row, **overrides})

    @classmethod
    def from_dict(cls, d: dict) -> "SampleConfig":
        d = dict(d)
        d["params"] = tuple(tuple(p) for p in d.get("params", ()))
        return cls(**d)


def frictionless(cm: ContactModel) -> bool:
    """Every contact surface has mu = 0."""
    return all(c.surface.mu == 0 for c in cm.contacts)


# Sample defaults per contact model, measured with ``bench.bnb --workload [--restrict]`` (numbers
# and commands in docs/tuning.md, "lvis sample defaults per model", "Horizon MIQP:
# Stewart-Trinkle mode rows", "Horizon MIQP: reach bounds under bnb" and "Humanoid samples: the
# root's and nodes' bounds under bnb"): (name, test, fields); the first row whose test holds
# applies.
MODEL_DEFAULTS = (
    ("several inputs (humanoid)", lambda cm: cm.nu > 1,
     {"backend": "bnb", "restrict": "all", "restrict_share": 0.5}),
    ("frictionless", frictionless, {"backend": "bnb", "bounds": "reach"}),
    ("one input with friction (the cart-pole, with its mode rows)", lambda cm: cm.nu == 1,
     {"backend": "bnb", "bounds": "reach"}),
)


@dataclass
class Sample:
    """One interval sample, flat so it is one Parquet row (see :mod:`.dataset`)."""

    key: str  # unique id: task and step, e.g. "it0003/r01/s042"
    x0: list[float]
    u: list[float]  # first input of the incumbent (NaN when there is none)
    J_lb: float
    J_ub: float
    gap: float
    status: str
    solve_time: float
    nodes: int
    backend: str
    warm_start: str  # which rollout seeded the solver ("" when none was feasible); a
    # restriction's name ("restrict:far") when the incumbent came from one
    ws_lqr: float  # cost of the LQR rollout (inf: infeasible for the horizon's bounds)
    ws_learned: float  # cost of the learned controller's rollout (inf: none / infeasible)
    resim_cost: float  # J_ub re-computed independently (the check; see check_sample)
    model: str
    dt: float
    N: int
    Q: list[float]
    R: list[float]
    walls: list[float]  # surface offsets along their normals (environment parameters)
    mu: list[float]
    iteration: int = -1
    rollout: int = -1
    step: int = -1
    applied: str = ""  # DAgger: which action was applied after this sample ("expert"/"learned")
    env_names: list[str] = field(default_factory=list)  # the model's environment parameters
    env: list[float] = field(default_factory=list)  # their values (5.5); [] in older datasets

    @property
    def usable(self) -> bool:
        """Has a finite interval (an incumbent and a bound)."""
        return bool(np.isfinite(self.J_ub) and np.isfinite(self.J_lb))

    def row(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_row(cls, row: dict) -> "Sample":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in row.items() if k in names})


def is_number(v) -> bool:
    """A finite real number that fits a float (not a bool; a JSON file may hold ints past it)."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def is_int(v) -> bool:
    """An integer (not a bool)."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def environment(cm: ContactModel) -> tuple[list[float], list[float]]:
    """Wall offsets ``n . p`` and friction of each contact surface (the environment's numbers)."""
    walls = [float(c.surface.normal @ c.surface.point) for c in cm.contacts]
    return walls, [float(c.surface.mu) for c in cm.contacts]


def env_columns(cm: ContactModel) -> dict:
    """The ``env_names`` and ``env`` fields of a sample of ``cm`` (``contact.params.values``)."""
    v = params.values(cm)
    return {"env_names": list(v), "env": [float(x) for x in v.values()]}


def env_value(sample: Sample, name: str, default: float) -> float:
    """A sample's value of the parameter ``name``; ``default`` (the model file's) when the
    sample predates the ``env`` columns or its model did not declare it."""
    return sample.env[sample.env_names.index(name)] if name in (sample.env_names or []) \
        else default


def check_sample(to: TrajOpt, result, sample: Sample, config: SampleConfig) -> Report:
    """The two checks of the module doc: ``interval`` (J_lb <= J_ub) and ``resimulated`` (the
    incumbent's inputs re-simulated on the optimiser's model cost J_ub, or its own trajectory
    solves every step's LCP and does; its value is that cost, NaN without an incumbent)."""
    tol = 1e-6 * max(1.0, abs(sample.J_ub)) if np.isfinite(sample.J_ub) else 0.0
    checks = [Check("interval", bool(sample.J_lb <= sample.J_ub + tol), sample.J_lb, sample.J_ub,
                    f"J_lb {sample.J_lb:.9g} vs J_ub {sample.J_ub:.9g} (status {sample.status})")]
    if result.x is None:
        checks.append(Check("resimulated", True, float("nan"), None, "no incumbent"))
        return Report(tuple(checks), f"sample {sample.key}")

    def matches(cost):
        return abs(cost - sample.J_ub) <= config.check_atol + config.check_rtol * abs(cost)

    # the solver's inputs meet their bounds to its feasibility tolerance (20.0000002 N)
    U = np.clip(result.value(to.horizon.u), to.contact_model.u_lo, to.contact_model.u_hi)
    try:
        traj = to.simulator.rollout(to.x0, _open_loop(U), to.horizon.N)
        cost, why = to.cost(traj.x, traj.u), None
    except (ContactError, LCPFailure) as err:
        cost, why = float("nan"), f"incumbent inputs cannot be re-simulated: {err}"
    if matches(cost):
        checks.append(Check("resimulated", True, cost, sample.J_ub, ""))
        return Report(tuple(checks), f"sample {sample.key}")
    why = why or f"J_ub {sample.J_ub:.9g} vs its re-simulated cost {cost:.9g}"
    own = lcs_trajectory_cost(to, result)  # Lemke may have followed another LCP solution
    if own is not None and matches(own):
        checks.append(Check("resimulated", True, own, sample.J_ub,
                            f"{why}; the incumbent's own trajectory solves every step's LCP "
                            f"and costs {own:.9g}"))
    else:
        checks.append(Check("resimulated", False, cost, sample.J_ub, why))
    return Report(tuple(checks), f"sample {sample.key}")


def lcs_trajectory_cost(to: TrajOpt, result, tol: float = 1e-5) -> float | None:
    """Eq. 5.4's cost of the incumbent's own states, inputs and forces if each step solves that
    step's LCP on the optimiser's model (eqs. 5.1, 5.3: dynamics rows, ``w >= 0``, ``y >= 0``,
    ``min(w, y) = 0``, to ``tol`` times the point's size), else None. With friction and several
    contacts a step's LCP can have more than one solution (Stewart-Trinkle), so an open-loop
    re-simulation by Lemke's method may follow another one."""
    hz, cm = to.horizon, to.contact_model
    X, U, W = (np.asarray(result.value(v), float) for v in (hz.x, hz.u, hz.w))
    t = tol * max(1.0, float(np.abs(X).max()), float(np.abs(W).max()), float(np.abs(U).max()))
    if np.abs(X[0] - to.x0).max() > t or (U < cm.u_lo - t).any() or (U > cm.u_hi + t).any():
        return None
    for k in range(hz.N):
        y = hz.lcs.gaps(X[k + 1], W[k])
        if (np.abs(hz.lcs.dynamics_residual(X[k], U[k], X[k + 1], W[k])).max() > t
                or W[k].min() < -t or y.min() < -t or np.minimum(W[k], y).max() > t):
            return None
    return to.cost(X, U)


def _open_loop(U: np.ndarray) -> Callable:
    k = iter(range(U.shape[0]))
    return lambda x: U[next(k)]


@dataclass(frozen=True)
class Plan:
    """A sample's incumbent: inputs ``u[0..N-1]`` and states ``x[0..N]`` of eq. 5.4."""

    u: np.ndarray
    x: np.ndarray

    def to_dict(self) -> dict:
        return {"u": self.u.tolist(), "x": self.x.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Plan":
        return cls(np.array(d["u"], float), np.array(d["x"], float))


class ShiftedPlan:
    """The previous DAgger state's plan one step on, for one rollout (5.3.2: any controller
    simulated on the optimiser's model is a feasible point): at step k, ``u = U[k+1] - K (x -
    X[k+1])`` clipped to the effort limits (the LQR gain tracks the plan), the LQR once it ends."""

    def __init__(self, plan: Plan, lqr_ctrl: LQR):
        self.plan, self.lqr, self.k = plan, lqr_ctrl, 1

    def __call__(self, x) -> np.ndarray:
        k, self.k = self.k, self.k + 1
        if k >= len(self.plan.u):
            return self.lqr(x)
        L = self.lqr
        return np.clip(self.plan.u[k] - L.K @ (np.asarray(x, float) - self.plan.x[k]),
                       L.u_lo, L.u_hi)


def warm_start(to: TrajOpt, controllers: dict[str, Callable]):
    """The cheapest feasible rollout of ``controllers`` (thesis 5.3.2: LQR and the learned
    controller; in DAgger also :class:`ShiftedPlan`): ``TrajOpt.best_warm_start``'s (name,
    values, cost, costs)."""
    return to.best_warm_start(controllers)


def solve_sample(to: TrajOpt, ws, config: SampleConfig):
    """The partial solve of eq. 5.4 (module doc): a ``Result`` with the full search's bound."""
    if config.restrict == "none":
        return solve(to.model, config.backend, time_limit=config.time_limit, gap=config.gap,
                     warm_start=ws, threads=config.threads, tighten=config.tighten,
                     settings=config.settings())
    res, _ = solve_restricted(to.model.compile(config.tighten), to, config.backend,
                              config.time_limit, config.gap, warm_start=ws,
                              settings=config.settings(), threads=config.threads,
                              restrictions=RESTRICT[config.restrict],
                              share=config.restrict_share,
                              clearance=config.restrict_clearance, clock=config.clock,
                              heuristic_backend=config.restrict_backend)
    return res


def make_sample(cm: ContactModel, x0, config: SampleConfig, lqr_ctrl: LQR,
                learned: Callable | None = None, key: str = "") -> Sample:
    """One checked interval sample from ``x0`` (module doc)."""
    return make_sample_and_plan(cm, x0, config, lqr_ctrl, learned, key)[0]


def make_sample_and_plan(cm: ContactModel, x0, config: SampleConfig, lqr_ctrl: LQR,
                         learned: Callable | None = None, key: str = "",
                         previous: Plan | None = None) -> tuple[Sample, Plan | None]:
    """:func:`make_sample` and its incumbent's :class:`Plan` (None without one); ``previous``,
    the plan of the rollout's previous state, adds :class:`ShiftedPlan` to the warm starts."""
    to = build_trajopt(cm, x0, N=config.N, lqr_ctrl=lqr_ctrl, bounds=config.bounds)
    ctrls = {"lqr": lqr_ctrl}
    if learned is not None:
        ctrls["learned"] = learned
    if previous is not None:
        ctrls["shifted"] = ShiftedPlan(previous, lqr_ctrl)
    name, ws, _, costs = warm_start(to, ctrls)
    res = solve_sample(to, ws, config)
    source = res.stats.get("incumbent_from", "search")
    if source != "search":
        name = source
    walls, mu = environment(cm)
    has = res.x is not None
    s = Sample(key=key, x0=[float(v) for v in to.x0],
               u=[float(v) for v in (cm.clip_input(res.value(to.horizon.u)[0]) if has
                                     else np.full(cm.nu, np.nan))],
               J_lb=float(res.bound), J_ub=float(res.objective) if has else float("inf"),
               gap=float(res.gap), status=res.status, solve_time=float(res.time),
               nodes=int(res.nodes), backend=res.backend, warm_start=name or "",
               ws_lqr=float(costs.get("lqr", np.inf)), ws_learned=float(costs.get("learned", np.inf)),
               resim_cost=float("nan"), model=cm.name, dt=float(cm.dt), N=int(to.horizon.N),
               Q=np.diag(cm.Q).tolist(), R=np.diag(cm.R).tolist(), walls=walls, mu=mu,
               **env_columns(cm))
    report = check_sample(to, res, s, config)
    if not report.ok:
        raise SampleCheckError(f"{report.subject} failed its checks: "
                               + "; ".join(c.detail for c in report.checks if not c.ok))
    s.resim_cost = report["resimulated"].value
    return s, (Plan(res.value(to.horizon.u), res.value(to.horizon.x)) if has else None)
