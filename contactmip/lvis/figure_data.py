"""The numbers behind an evaluation's figures (thesis 5.4.1): fresh interval samples along a
slice with the learned and LQR cost-to-go (Fig. 5-4), both cost-to-go functions on the
q1 = q2 = 0 plane (Fig. 5-8) and the LVIS recovery from a pole velocity of 8 rad/s (Fig. 5-6).
Computed here; :mod:`contactmip.viz.lvis` only draws them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactmip.contact import ContactModel, Simulator, Trajectory

from .collect import SampleTask, model_by_name
from .controllers import lvis_controller
from .sample import Sample


@dataclass(frozen=True)
class IntervalSlice:
    """Fig. 5-4: samples' [J_lb, J_ub] over ``x0[axis]`` (other states 0) and both cost-to-go
    functions along the same line."""

    axis: int  # state coordinate varied along the slice
    label: str  # its axis label
    x: np.ndarray  # each sample's x0[axis]
    lower: np.ndarray  # each sample's J_lb
    upper: np.ndarray  # each sample's J_ub
    line: np.ndarray  # 200 points from min(x) to max(x) ([-8, 8] without samples)
    learned: np.ndarray  # learned cost-to-go along the line
    lqr: np.ndarray  # LQR cost-to-go along the line


@dataclass(frozen=True)
class CostToGoPlane:
    """Fig. 5-8: learned and LQR cost-to-go at x = (0, 0, cart velocity, pole velocity)."""

    cart_velocity: np.ndarray  # (n,) m/s
    pole_velocity: np.ndarray  # (n,) rad/s
    learned: np.ndarray  # (n, n), [cart, pole]
    lqr: np.ndarray  # (n, n)


@dataclass(frozen=True)
class EvalFigures:
    """Everything the evaluation's figures draw."""

    grid: int  # grid cells per axis of the grids
    grids: dict  # per engine, per controller its runs in grid order (evaluate.evaluate_grid)
    samples: list  # the run's training samples (Fig. 5-5)
    time_limit: float  # the samples' MIQP time limit [s]
    events: list  # the run's event log (training curve)
    slice: IntervalSlice | None  # None when no fresh slice samples were asked for
    cost_to_go: CostToGoPlane
    model: ContactModel  # the plant of the recovery
    recovery: Trajectory  # Fig. 5-6


def interval_slice(samples: list[Sample], net, lqr_ctrl, axis: int = 2,
                   label: str = "cart velocity [m/s]") -> IntervalSlice:
    """Fig. 5-4's data from ``samples`` taken along ``x0[axis]``."""
    xs = np.array([s.x0[axis] for s in samples])
    line = np.linspace(xs.min(), xs.max(), 200) if xs.size else np.linspace(-8, 8, 200)
    X = np.zeros((line.size, 4))
    X[:, axis] = line
    return IntervalSlice(axis, label, xs, np.array([s.J_lb for s in samples]),
                         np.array([s.J_ub for s in samples]), line,
                         np.array([float(net(x)[0]) for x in X]),
                         np.array([lqr_ctrl.cost_to_go(x) for x in X]))


def slice_samples(run, count: int, pool) -> list[Sample]:
    """``count`` fresh usable interval samples with cart velocity in linspace(-8, 8), other
    states 0, by the run's own sample configuration."""
    states = tuple((0.0, 0.0, float(v), 0.0) for v in np.linspace(-8, 8, count))
    tasks = [SampleTask(f"slice{i}", (s,), run.config.sample, run.config.model)
             for i, s in enumerate(states)]
    return [s for _, res in pool.run(tasks) for s in res if s.usable]


def cost_to_go_plane(net, lqr_ctrl, n: int = 41) -> CostToGoPlane:
    """Fig. 5-8's data on an ``n`` x ``n`` grid of the evaluation's velocity box."""
    xd, td = np.linspace(-8, 8, n), np.linspace(-np.pi, np.pi, n)
    J = np.zeros((n, n))
    S = np.zeros((n, n))
    for i, a in enumerate(xd):
        for j, b in enumerate(td):
            x = np.array([0.0, 0.0, a, b])
            J[i, j], S[i, j] = float(net(x)[0]), lqr_ctrl.cost_to_go(x)
    return CostToGoPlane(xd, td, J, S)


def recovery(cm, controller, x0=(0.0, 0.0, 0.0, 8.0), seconds: float = 1.5,
             dt: float = 0.01) -> Trajectory:
    """Fig. 5-6: ``controller`` from ``x0`` on the re-linearised plant."""
    sim = Simulator(cm, dt=dt, relinearize=True)
    return sim.rollout(np.array(x0, float), controller, int(round(seconds / dt)))


def figure_data(run, grids: dict, nets: dict, samples: list, events: list, grid: int,
                slice_count: int, pool) -> EvalFigures:
    """The data of every evaluation figure of ``run``; fresh slice samples run on ``pool``."""
    cm, L = model_by_name(run.config.model)
    fresh = interval_slice(slice_samples(run, slice_count, pool), nets["cost"], L) \
        if slice_count else None
    return EvalFigures(grid, grids, samples, run.config.sample.time_limit or 0, events, fresh,
                       cost_to_go_plane(nets["cost"], L), cm,
                       recovery(cm, lvis_controller(cm, nets["cost"])))
