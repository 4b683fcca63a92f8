"""The data of Fig. 5-14 (thesis 5.5): the learned cost-to-go of a run that varies an
environment parameter, over the initial cart velocity and that parameter (the wall distance) at
an otherwise nominal state, beside the LQR cost-to-go and fresh interval samples, and the
cut-off line where the learned cost leaves the LQR cost.

The thesis explains the cut-off: the pole tip moving at the cart's initial velocity ``v``
reaches a wall at distance ``d`` within the optimiser's horizon ``T = N h`` (0.5 s) when
``d < T |v|``; beyond that line the walls cannot matter and the cost-to-go is LQR's.
:func:`cutoff` finds, for each velocity, the distance at which the learned cost comes within a
relative ``margin`` of the reference (LQR), going out from the nearest wall;
:func:`fit_slope` fits ``d = a |v|`` to those points, to be compared with ``a = T``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactmip.errors import InputError

from .collect import SampleTask, model_by_name
from .nets import Conditioned
from .sample import is_number

MARGIN = 0.1  # relative departure from the LQR cost that marks the cut-off
MIN_VELOCITY = 1.0  # m/s; slower, the LQR cost (< ~300) is small beside the net's own error


@dataclass(frozen=True)
class CutOff:
    """Where the learned cost leaves the reference, and the fitted line ``d = slope |v|``."""

    margin: float  # relative departure |J - ref| / ref that marks it
    velocity: np.ndarray  # |v| of each velocity with a cut-off inside the distance range
    distance: np.ndarray  # its cut-off distance
    slope: float  # least-squares a of d = a |v| (NaN without points)
    horizon: float  # T = N h of the samples: the thesis' line d = T |v|
    rule: str = "inner"  # how the points were found (cutoff)
    other_slope: float = float("nan")  # the slope by the other rule, for comparison

    @property
    def relative_error(self) -> float:
        return abs(self.slope - self.horizon) / self.horizon


@dataclass(frozen=True)
class WallFigure:
    """Everything Fig. 5-14 draws."""

    parameter: str  # the environment parameter on the distance axis
    velocity: np.ndarray  # (n_v,) initial cart velocity [m/s]
    distance: np.ndarray  # (n_d,) parameter values [m]
    learned: np.ndarray  # (n_v, n_d) learned cost-to-go
    lqr: np.ndarray  # (n_v,) LQR cost-to-go (the walls do not enter it)
    trained: tuple[float, float]  # the parameter's training range
    samples: dict  # fresh samples: arrays v, d, lower, upper, learned (the net there), seed
    cut: CutOff
    nominal: float  # the model file's value of the parameter
    fixed: np.ndarray | None = None  # (n_v,) a fixed-environment run's cost at ``nominal``


def cutoff(velocity, distance, J, ref, margin: float = MARGIN, min_velocity: float = 0.0,
           rule: str = "inner") -> tuple[np.ndarray, np.ndarray]:
    """For each velocity ``v`` with ``|v| >= min_velocity`` and ``ref > 0`` (rows of ``J``, one
    column per ``distance``, ascending), where the learned cost meets the reference: with
    ``rule="inner"`` the first distance, going out from the nearest wall, at which
    ``|J - ref| / ref`` falls below ``margin``; with ``"outer"`` the largest distance at which it
    is still at least ``margin``; linearly interpolated between the grid points either side.
    Velocities whose cost is within the margin at the nearest distance, or off at the largest
    (the wall in reach everywhere), are left out. Returns ``(|v|, d)``."""
    v, d, J = np.asarray(velocity, float), np.asarray(distance, float), np.asarray(J, float)
    if rule not in ("inner", "outer"):
        raise InputError(f"cut-off rule must be inner or outer, not {rule!r}")
    if J.shape != (v.size, d.size) or np.any(np.diff(d) <= 0):
        raise InputError(f"cutoff needs J of shape (velocities, distances) = {(v.size, d.size)} "
                         f"over ascending distances, not {J.shape}")
    ref = np.broadcast_to(np.asarray(ref, float).reshape(-1, 1), J.shape)
    vs, ds = [], []
    for i in range(v.size):
        if abs(v[i]) < min_velocity or not (ref[i] > 0).all():
            continue
        rel = np.abs(J[i] - ref[i]) / ref[i]
        off = rel >= margin
        if off[-1] or not off[0]:
            continue
        # k: an off point with k + 1 back within the margin
        k = int(np.flatnonzero(~off)[0]) - 1 if rule == "inner" else int(np.flatnonzero(off).max())
        r0, r1 = rel[k], rel[k + 1]
        t = (r0 - margin) / (r0 - r1)
        vs.append(abs(v[i]))
        ds.append(d[k] + t * (d[k + 1] - d[k]))
    return np.array(vs), np.array(ds)


def fit_slope(v, d) -> float:
    """Least squares ``a`` of ``d = a v`` (a line through the origin, as the thesis' is)."""
    v, d = np.asarray(v, float), np.asarray(d, float)
    return float(v @ d / (v @ v)) if v.size and (v @ v) > 0 else float("nan")


def learned_surface(net, cm, parameter: str, vary: tuple[str, ...], defaults: dict,
                    velocity, distance) -> np.ndarray:
    """``J(x, theta)`` at ``x = x* + v e_cart_velocity`` for every (velocity, distance); the
    other varied parameters at their nominal values."""
    J = np.zeros((len(velocity), len(distance)))
    for j, dj in enumerate(distance):
        f = Conditioned(net, _theta(parameter, dj, vary, defaults))
        for i, vi in enumerate(velocity):
            J[i, j] = float(f(_cart(cm, vi))[0])
    return J


def _theta(parameter: str, value: float, vary, defaults: dict) -> tuple[float, ...]:
    """The nets' extra inputs: ``value`` for ``parameter``, the nominal values for the rest."""
    return tuple(value if n == parameter else defaults[n] for n in vary)


def _cart(cm, v: float) -> np.ndarray:
    """The nominal state with cart velocity ``v`` (the first velocity coordinate)."""
    x = cm.x_star.copy()
    x[cm.n] += v
    return x


def fresh_samples(run, parameter: str, count: int, seed: int, velocity_range, distance_range,
                  pool) -> dict:
    """``count`` interval samples at ``x* + v e_cart_velocity`` with ``v`` and the parameter
    uniform in the given ranges, drawn from ``seed`` (held out: not the run's own data), solved
    with the run's sample configuration; arrays of the usable ones."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(*velocity_range, count)
    d = rng.uniform(*distance_range, count)
    cm, _ = model_by_name(run.config.model)
    tasks = [SampleTask(f"wall{i:03d}", (tuple(float(a) for a in _cart(cm, v[i])),),
                        run.config.sample, run.config.model, ((parameter, float(d[i])),))
             for i in range(count)]
    out = {"v": [], "d": [], "lower": [], "upper": []}
    for task, res in pool.run(tasks):
        for s in res:
            if s.usable:
                out["v"].append(s.x0[cm.n])
                out["d"].append(task.env[0][1])
                out["lower"].append(s.J_lb)
                out["upper"].append(s.J_ub)
    return {k: np.array(a) for k, a in out.items()} | {"seed": int(seed)}


def wall_figure(run, nets: dict, pool, parameter: str = "wall_distance", velocity=None,
                distance=None, samples: int = 24, seed: int = 0, margin: float = MARGIN,
                fixed_net=None) -> WallFigure:
    """Fig. 5-14's data for the run (module doc). Default axes: cart velocity in [-6, 6] m/s
    (61 points), the parameter from 0.8x its low to 1.25x its high (43 points); the cut-off is
    fitted inside the training range only. ``fixed_net``: the cost net of a run trained at the
    nominal value alone (the thesis' black line, 5.4.1's net), drawn along the velocity axis."""
    cfg = run.config
    if parameter not in cfg.vary:
        raise InputError(f"Fig. 5-14 needs a run that varies {parameter}; this one varies "
                         f"{', '.join(cfg.vary) or 'nothing'}")
    if not (is_number(margin) and 0 < margin < 1):
        raise InputError(f"cut-off margin must be in (0, 1), not {margin!r}")
    cm, L = model_by_name(cfg.model)
    p = cm.parameters[parameter]
    velocity = np.linspace(-6, 6, 61) if velocity is None else np.asarray(velocity, float)
    distance = np.linspace(0.8 * p.low, 1.25 * p.high, 43) if distance is None \
        else np.asarray(distance, float)
    defaults = cfg.env_defaults()
    J = learned_surface(nets["cost"], cm, parameter, cfg.vary, defaults, velocity, distance)
    X = [_cart(cm, v) for v in velocity]
    S = np.array([L.cost_to_go(x) for x in X])
    inside = (distance >= p.low - 1e-12) & (distance <= p.high + 1e-12)
    vs, ds = cutoff(velocity, distance[inside], J[:, inside], S, margin, MIN_VELOCITY)
    outer = cutoff(velocity, distance[inside], J[:, inside], S, margin, MIN_VELOCITY, "outer")
    horizon = (cfg.sample.N or cm.horizon) * cm.dt
    cut = CutOff(margin, vs, ds, fit_slope(vs, ds), horizon, "inner", fit_slope(*outer))
    fresh = fresh_samples(run, parameter, samples, seed, (velocity[0], velocity[-1]),
                          (p.low, p.high), pool) if samples else \
        {k: np.zeros(0) for k in ("v", "d", "lower", "upper")} | {"seed": int(seed)}
    fresh["learned"] = np.array([
        learned_surface(nets["cost"], cm, parameter, cfg.vary, defaults, [vv], [dd])[0, 0]
        for vv, dd in zip(fresh["v"], fresh["d"])])
    fixed = None if fixed_net is None else np.array([float(fixed_net(x)[0]) for x in X])
    return WallFigure(parameter, velocity, distance, J, S, (p.low, p.high), fresh, cut,
                      p.nominal, fixed)


def summary(fig: WallFigure) -> dict:
    """The figure's numbers for a report: the fit and how the fresh intervals hold the net."""
    s = fig.samples
    lo, hi, J = s["lower"], s["upper"], s["learned"]
    tol = 1e-6 * np.maximum(1.0, np.abs(hi))
    within = (J >= lo - tol) & (J <= hi + tol)
    below = J < lo - tol
    return {"parameter": fig.parameter, "margin": fig.cut.margin, "slope": fig.cut.slope,
            "rule": fig.cut.rule, "outer_slope": fig.cut.other_slope,
            "horizon": fig.cut.horizon, "relative_error": fig.cut.relative_error,
            "cutoff_points": int(fig.cut.velocity.size),
            "cutoff": [[float(a), float(b)] for a, b in zip(fig.cut.velocity, fig.cut.distance)],
            "fresh_samples": int(lo.size), "fresh_seed": s["seed"],
            "learned_within_interval": int(within.sum()), "learned_below_lower": int(below.sum()),
            "learned_above_upper": int((~within & ~below).sum())}
