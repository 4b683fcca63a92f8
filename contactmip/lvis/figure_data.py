"""The numbers behind an evaluation's figures (thesis 5.4.1, 5.4.2): the grid's axes and each
controller's grid of runs (Figs. 5-7, 5-11, 5-13), the zero-step capture region over them
(Fig. 5-12), an animated run (Figs. 5-6, 5-10) and, for a trained run, fresh interval samples
along the grid's first axis with the learned and LQR cost-to-go (Fig. 5-4) and both cost-to-go
functions on the grid's plane (Fig. 5-8). Computed here; :mod:`contactmip.viz.lvis` only draws
them."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from contactmip.contact import ContactModel, Simulator, Trajectory

from .capture import capture_region
from .collect import SampleTask, model_by_name
from .sample import Sample

ENGINE_LABELS = {"lcp": "LCP simulator", "mujoco": "MuJoCo"}


@dataclass(frozen=True)
class GridAxes:
    """The two axes of an evaluation grid (its runs are row-major over them)."""

    names: tuple[str, str]  # state coordinate of each axis, v[joint]
    index: tuple[int, int]  # their positions in the state
    ranges: tuple[tuple[float, float], tuple[float, float]]
    counts: tuple[int, int]
    units: tuple[str, str]  # m/s or rad/s

    @property
    def values(self) -> tuple[np.ndarray, np.ndarray]:
        return tuple(np.linspace(lo, hi, n) for (lo, hi), n in zip(self.ranges, self.counts))

    @property
    def shape(self) -> tuple[int, int]:
        return self.counts

    @property
    def size(self) -> int:
        return self.counts[0] * self.counts[1]

    @property
    def labels(self) -> tuple[str, str]:
        return tuple(f"initial {n} [{u}]" for n, u in zip(self.names, self.units))

    def array(self, runs: list[dict], key: str) -> np.ndarray:
        """``r[key]`` of each run at its cell, ``shape``; NaN where no run was made."""
        out = np.full(self.size, np.nan)
        for r in runs:
            out[r["index"]] = float(r[key])
        return out.reshape(self.shape)


@dataclass(frozen=True)
class IntervalSlice:
    """Fig. 5-4: samples' [J_lb, J_ub] over ``x0[axis]`` (other states nominal) and both
    cost-to-go functions along the same line."""

    axis: int  # state coordinate varied along the slice
    label: str  # its axis label
    x: np.ndarray  # each sample's x0[axis]
    lower: np.ndarray  # each sample's J_lb
    upper: np.ndarray  # each sample's J_ub
    line: np.ndarray  # 200 points from min(x) to max(x) (``span`` without samples)
    learned: np.ndarray  # learned cost-to-go along the line
    lqr: np.ndarray  # LQR cost-to-go along the line


@dataclass(frozen=True)
class CostToGoPlane:
    """Fig. 5-8: learned and LQR cost-to-go on the grid's plane (the nominal state with the two
    axes' velocities set)."""

    first: np.ndarray  # (n,) values of the first axis
    second: np.ndarray  # (n,) values of the second axis
    labels: tuple[str, str]
    learned: np.ndarray  # (n, n), [first, second]
    lqr: np.ndarray  # (n, n)


@dataclass(frozen=True)
class CaptureOverlay:
    """Fig. 5-12: the cells whose instantaneous capture point lies between the feet
    (``lvis.capture``) and the stabilised cells of each complete grid, ``[first, second]``."""

    lateral: np.ndarray  # values of the first axis (the base's lateral velocity)
    angular: np.ndarray  # values of the second axis (its angular velocity)
    region: np.ndarray  # bool, ICP between the feet
    stabilised: dict  # "controller, engine" -> bool grid


@dataclass(frozen=True)
class EvalFigures:
    """Everything the evaluation's figures draw; the trained run's parts are None without one."""

    axes: GridAxes
    grids: dict  # per engine, per controller its runs in grid order (evaluate.evaluate_grid)
    model: ContactModel  # the plant of the animated run
    recovery: Trajectory | None  # the animated run; None when the model file declares none
    recovery_controller: str  # its controller
    capture: CaptureOverlay | None  # None for a model without feet (no lqr_contacts)
    samples: list | None = None  # the run's training samples (Fig. 5-5)
    time_limit: float = 0.0  # the samples' MIQP time limit [s]
    events: list | None = None  # the run's event log (training curve)
    slice: IntervalSlice | None = None  # None when no fresh slice samples were asked for
    cost_to_go: CostToGoPlane | None = None


def _line_states(x_star, axis: int, values) -> np.ndarray:
    X = np.tile(np.asarray(x_star, float), (len(values), 1))
    X[:, axis] = values
    return X


def interval_slice(samples: list[Sample], net, lqr_ctrl, axis: int = 2,
                   label: str = "cart velocity [m/s]", span=(-8.0, 8.0)) -> IntervalSlice:
    """Fig. 5-4's data from ``samples`` taken along ``x0[axis]``, other states at the LQR's
    nominal state."""
    xs = np.array([s.x0[axis] for s in samples])
    line = np.linspace(xs.min(), xs.max(), 200) if xs.size else np.linspace(*span, 200)
    X = _line_states(lqr_ctrl.x_star, axis, line)
    return IntervalSlice(axis, label, xs, np.array([s.J_lb for s in samples]),
                         np.array([s.J_ub for s in samples]), line,
                         np.array([float(net(x)[0]) for x in X]),
                         np.array([lqr_ctrl.cost_to_go(x) for x in X]))


def slice_samples(run, count: int, pool, axes: GridAxes, x_star) -> list[Sample]:
    """``count`` fresh usable interval samples along the grid's first axis (its range), other
    states nominal, by the run's own sample configuration."""
    states = _line_states(x_star, axes.index[0], np.linspace(*axes.ranges[0], count))
    tasks = [SampleTask(f"slice{i}", (tuple(float(v) for v in s),), run.config.sample,
                        run.config.model) for i, s in enumerate(states)]
    return [s for _, res in pool.run(tasks) for s in res if s.usable]


def cost_to_go_plane(net, lqr_ctrl, axes: GridAxes, n: int = 41) -> CostToGoPlane:
    """Fig. 5-8's data on an ``n`` x ``n`` grid of the evaluation's velocity box."""
    a, b = (np.linspace(lo, hi, n) for lo, hi in axes.ranges)
    J = np.zeros((n, n))
    S = np.zeros((n, n))
    x = np.array(lqr_ctrl.x_star, float)
    for i, va in enumerate(a):
        for j, vb in enumerate(b):
            x[axes.index[0]], x[axes.index[1]] = va, vb
            J[i, j], S[i, j] = float(net(x)[0]), lqr_ctrl.cost_to_go(x)
    return CostToGoPlane(a, b, axes.labels, J, S)


def capture_overlay(cm: ContactModel, axes: GridAxes, grids: dict) -> CaptureOverlay | None:
    """Fig. 5-12's data: the capture region on the grid (first axis the lateral velocity, the
    second the angular one) and the stabilised cells of every complete grid; None for a model
    without feet."""
    if not cm.lqr_contacts:
        return None
    a, b = axes.values
    region = capture_region(cm, a, b, lateral_joint=axes.index[0] - cm.n,
                            angular_joint=axes.index[1] - cm.n)
    stab = {f"{c}, {ENGINE_LABELS.get(e, e)}": axes.array(runs, "stabilised").astype(bool)
            for e, by in grids.items() for c, runs in by.items() if len(runs) == axes.size}
    return CaptureOverlay(a, b, region, stab)


def capture_counts(overlay: CaptureOverlay, grids: dict) -> dict:
    """The capture region's share of the grid and, per engine and controller, the stabilised
    runs inside and outside it (over the cells that were run)."""
    region = overlay.region.reshape(-1)
    out = {"fraction": float(region.mean()), "cells": int(region.sum()), "of": int(region.size),
           "engines": {}}
    for e, by in grids.items():
        out["engines"][e] = {c: {
            "stabilised_inside": sum(bool(r["stabilised"] and region[r["index"]]) for r in runs),
            "stabilised_outside": sum(bool(r["stabilised"] and not region[r["index"]])
                                      for r in runs),
            "runs_inside": sum(bool(region[r["index"]]) for r in runs), "runs": len(runs)}
            for c, runs in by.items()}
    return out


def recovery(cm, controller, x0, seconds: float = 1.5, dt: float = 0.01) -> Trajectory:
    """Figs. 5-6 / 5-10: ``controller`` from ``x0`` on the re-linearised plant."""
    sim = Simulator(cm, dt=dt, relinearize=True)
    return sim.rollout(np.array(x0, float), controller, int(round(seconds / dt)))


def grid_figures(cm, axes: GridAxes, grids: dict, animated: tuple[str, object],
                 recovery_x0) -> EvalFigures:
    """The figures' data that needs no trained run: the grids, the capture region and the
    animated run of ``animated = (name, controller)`` from ``recovery_x0`` (None: none)."""
    name, ctrl = animated
    traj = None if recovery_x0 is None else recovery(cm, ctrl, recovery_x0)
    return EvalFigures(axes, grids, cm, traj, name, capture_overlay(cm, axes, grids))


def figure_data(run, grids: dict, nets: dict, samples: list, events: list, axes: GridAxes,
                slice_count: int, pool, animated: tuple[str, object],
                recovery_x0) -> EvalFigures:
    """The data of every evaluation figure of ``run``; fresh slice samples run on ``pool``."""
    cm, L = model_by_name(run.config.model)
    fresh = interval_slice(slice_samples(run, slice_count, pool, axes, cm.x_star), nets["cost"],
                           L, axes.index[0], axes.labels[0].replace("initial ", ""),
                           axes.ranges[0]) if slice_count else None
    base = grid_figures(cm, axes, grids, animated, recovery_x0)
    return replace(base, samples=samples, time_limit=run.config.sample.time_limit or 0,
                   events=events, slice=fresh, cost_to_go=cost_to_go_plane(nets["cost"], L, axes))
