"""The evaluation protocol of thesis 5.4.1 / 5.4.2 and the summary of a run.

Each controller runs ``seconds`` (4 s) from the nominal state with the initial velocities of the
model file's ``[evaluation]`` grid (``contact.spec.Evaluation``: the cart-pole's cart velocity
``linspace(-8, 8, 11)`` x pole velocity ``linspace(-pi, pi, 11)``, the humanoid's base lateral
velocity ``linspace(-1.5, 1.5, 15)`` x angular velocity ``linspace(-pi, pi, 15)``), at 100 Hz
on a plant (``engine``): ``"lcp"``, the re-linearised LCP simulator the optimiser's model comes
from (the LCS rebuilt at every state), or ``"mujoco"``, MuJoCo's soft contact
(:class:`~contactmip.contact.MujocoSimulator` with the stated
:class:`~contactmip.contact.MujocoOptions`, its own timesteps inside each controller period),
the independent check the thesis makes by evaluating its humanoid in a simulator other than its
training model (5.4.2). The score of a run is its accumulated running cost
``sum dt (x'Qx + u'Ru)``; a run is *stabilised* by the model file's rule: that cost below its
``max_cost`` (the original's thresholds: 100 for the cart-pole, 500 for the humanoid) and the
final state within its ``final`` tolerances of nominal (the cart-pole near upright, the humanoid
standing), on either plant. A run whose plant step or controller fails is not stabilised and
keeps the cost accumulated until then (``failed`` says why: e.g. a one-step MIQP that refuses a
state the plant pushed past a joint limit); in MuJoCo a produced state that is
not finite, a step on which MuJoCo warns (it diverged), or a contact deeper than the LCP
simulator's ``max_penetration`` is such a failure.

The controllers are those of a trained run (:data:`CONTROLLERS`, the one-bound baselines) and
the two that need no net (:data:`BASELINES_WITHOUT_NETS`): the LQR policy itself
(``contact.lqr``, the humanoid's designed in the nullspace of its feet) and MPC + LQR.
"""
from __future__ import annotations

import functools
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from contactmip.contact import (ContactError, ContactModel, LCPFailure, MujocoOptions,
                                MujocoSimulator, SimulationError, Simulator)
from contactmip.contact.spec import EvalProtocol, evaluation
from contactmip.errors import InputError

from .collect import LocalPool, model_by_name
from .controllers import PolicyController, lvis_controller, mpc_lqr_controller
from .errors import NoContactModeError
from .figure_data import (EvalFigures, GridAxes, capture_counts, capture_overlay, figure_data,
                          grid_figures)
from .nets import MirrorAveraged, NumpyMLP

CONTROLLERS = ("LVIS", "MPC + LQR", "policy net")
BASELINES = {"upper-bound only": "upper", "lower-bound only": "lower"}
MIRRORED = "LVIS (mirror-averaged)"  # LVIS on the even part of the learned cost
LQR_POLICY = "LQR"  # the LQR policy itself, u = u* - K (x - x*)
BASELINES_WITHOUT_NETS = (LQR_POLICY, "MPC + LQR")
NET_OF = {"LVIS": "cost", MIRRORED: "cost", "policy net": "policy", **BASELINES}
ENGINES = ("lcp", "mujoco")  # the plants of an evaluation (module doc)


@functools.lru_cache(maxsize=None)
def _protocol(model: str) -> EvalProtocol:
    return evaluation(model)


def protocol(model) -> EvalProtocol:
    """The evaluation protocol of ``model``: a shipped name or model file, or a
    :class:`ContactModel` of a shipped model (by its name); a model file without an
    ``[evaluation]`` table raises ``ModelFileError``."""
    return _protocol(model.name if isinstance(model, ContactModel) else str(model))


def _model(model) -> ContactModel:
    return model if isinstance(model, ContactModel) else model_by_name(model)[0]


def grid_axes(model, grid: int | None = None) -> GridAxes:
    """The axes of ``model``'s evaluation grid; ``grid`` cells per axis instead of the model
    file's counts."""
    if grid is not None and (isinstance(grid, bool) or not isinstance(grid, (int, np.integer))
                             or grid < 1):
        raise InputError(f"grid must be an integer >= 1 (cells per axis), not {grid!r}")
    cm = _model(model)
    axes = protocol(model).axes
    index = tuple(cm.n + cm.robot.joint_index(a.joint) for a in axes)
    kinds = [cm.robot.model.joints[cm.robot.joint_index(a.joint) + 1].shortname() for a in axes]
    units = tuple("m/s" if k.startswith("JointModelP") else "rad/s" for k in kinds)  # prismatic
    return GridAxes(names=tuple(a.state for a in axes), index=index,
                    ranges=tuple((a.lo, a.hi) for a in axes),
                    counts=tuple(a.count if grid is None else int(grid) for a in axes),
                    units=units)


def grid_states(model, grid: int | None = None) -> np.ndarray:
    """Initial states of the grid (module doc), row-major over (first axis, second axis): the
    nominal state with the two axes' velocities set."""
    cm = _model(model)
    ax = grid_axes(model, grid)
    a, b = ax.values
    X = np.tile(np.asarray(cm.x_star, float), (a.size * b.size, 1))
    X[:, ax.index[0]] = np.repeat(a, b.size)
    X[:, ax.index[1]] = np.tile(b, a.size)
    return X


def stabilised(cost: float, x, failed: str, model="cartpole") -> bool:
    """The model file's rule (module doc) for a run of accumulated ``cost`` ending at ``x``."""
    rule = protocol(model)
    cm = _model(model)
    names = cm.state_names
    x = np.asarray(x, float)
    return bool(not failed and cost < rule.max_cost
                and all(abs(x[names.index(s)] - cm.x_star[names.index(s)]) <= tol
                        for s, tol in rule.final))


@dataclass
class TimedPolicy:
    """A controller ``u = policy(x)`` that records each tick's latency (s)."""

    policy: Callable
    name: str
    latency: list = field(default_factory=list)

    def __call__(self, x) -> np.ndarray:
        t0 = time.perf_counter()
        u = self.policy(np.asarray(x, float))
        self.latency.append(time.perf_counter() - t0)
        return u


def check_controllers(controllers, nets: dict) -> None:
    """Refuse an unknown controller name, or one whose net ``nets`` lacks, before any run."""
    known = (*CONTROLLERS, *BASELINES, MIRRORED, LQR_POLICY)
    for c in controllers:
        if c not in known:
            raise InputError(f"unknown controller {c!r}; the controllers are {', '.join(known)}")
        if c in NET_OF and NET_OF[c] not in nets:
            raise InputError(f"controller {c!r} needs a trained {NET_OF[c]!r} net (a run with "
                             f"it); without a run only {', '.join(BASELINES_WITHOUT_NETS)} can "
                             f"be evaluated")
    if not controllers:
        raise InputError("no controller to evaluate")


def make_controller(name: str, cm, L, nets: dict[str, NumpyMLP],
                    onestep_time_limit: float | None = None):
    """A controller of the evaluation by its display name; ``onestep_time_limit`` (s per tick)
    bounds the one-step MIQP where a model needs it (several inputs: the humanoid), whose
    answers are re-checked against the tick's rows (``lvis.onestep``)."""
    limit = {"time_limit": onestep_time_limit}
    if name == LQR_POLICY:
        return TimedPolicy(L, LQR_POLICY)
    if name == "LVIS":
        return lvis_controller(cm, nets["cost"], **limit)
    if name == "MPC + LQR":
        return mpc_lqr_controller(cm, L, **limit)
    if name == "policy net":
        return PolicyController(cm, nets["policy"])
    if name == MIRRORED:
        c = lvis_controller(cm, MirrorAveraged(nets["cost"]), **limit)
        c.name = name
        return c
    if name in BASELINES:
        c = lvis_controller(cm, nets[BASELINES[name]], **limit)
        c.name = name
        return c
    raise ValueError(f"unknown controller {name!r}")


def plant(cm, engine: str = "lcp", dt: float = 0.01, mujoco: MujocoOptions = MujocoOptions()):
    """``step(x, u) -> x_next`` of one controller period on ``engine`` (module doc); building a
    MuJoCo plant raises EngineUnavailable when MuJoCo is not installed."""
    if engine == "lcp":
        sim = Simulator(cm, dt=dt, relinearize=True)
        return lambda x, u: sim.step(x, u, check_penetration=False).x_next
    if engine == "mujoco":
        mj = MujocoSimulator(cm, mujoco, dt=dt)
        limit = Simulator(cm, dt=dt).max_penetration

        def step(x, u):
            x = mj.step(x, u, check_penetration=False).x_next
            if not np.isfinite(x).all():
                raise SimulationError(f"{cm.name}: MuJoCo gave a state that is not finite")
            g = cm.gaps(x)
            if g.size and -g.min() > limit:
                i = int(np.argmin(g))
                raise SimulationError(f"{cm.name}: contact {cm.contacts[i].name} is "
                                      f"{-g[i]:.3g} m inside its surface in MuJoCo, beyond the "
                                      f"limit {limit:g} m")
            return x
        return step
    raise InputError(f"unknown engine {engine!r}; the engines are {', '.join(ENGINES)}")


def episode(cm, controller, x0, seconds: float = 4.0, dt: float = 0.01, engine: str = "lcp",
            mujoco: MujocoOptions = MujocoOptions()):
    """One run (module doc): ``(cost, final state, ticks, failure message, states)``."""
    step = plant(cm, engine, dt, mujoco)
    x = np.array(x0, float)
    Q, R, xs, us = cm.Q, cm.R, cm.x_star, cm.u_star
    cost, failed, X = 0.0, "", [x]
    steps = int(round(seconds / dt))
    for k in range(steps):
        try:
            u = cm.clip_input(controller(x))
        except (NoContactModeError, ContactError) as err:  # no mode, or a state it refuses
            failed = f"controller at tick {k}: {err}"
            break
        dx, du = x - xs, u - us
        cost += dt * float(dx @ Q @ dx + du @ R @ du)
        try:
            x = step(x, u)
        except (ContactError, LCPFailure, SimulationError) as err:
            failed = f"plant at tick {k}: {err}"
            break
        X.append(x)
    return cost, x, len(X) - 1, failed, np.array(X)


@dataclass(frozen=True)
class EvalTask:
    """Runs of one controller from some grid states."""

    name: str
    controller: str
    nets: dict
    states: tuple[tuple[float, ...], ...]
    index: tuple[int, ...]
    seconds: float = 4.0
    model: str = "cartpole"
    engine: str = "lcp"
    mujoco: MujocoOptions = MujocoOptions()
    onestep_time_limit: float | None = None
    env: tuple = ()  # (parameter, value) pairs of the plant's and controllers' environment

    def run(self) -> list[dict]:
        cm, L = model_by_name(self.model, self.env)
        out = []
        for i, x0 in zip(self.index, self.states):
            t0, c0 = time.perf_counter(), time.process_time()
            ctrl = make_controller(self.controller, cm, L, self.nets, self.onestep_time_limit)
            cost, x, ticks, failed, X = episode(cm, ctrl, x0, self.seconds, engine=self.engine,
                                                mujoco=self.mujoco)
            lat = np.array(ctrl.latency) * 1e3
            out.append({"controller": self.controller, "index": i, "x0": list(x0),
                        "cost": cost, "final": x.tolist(), "ticks": ticks, "failed": failed,
                        "stabilised": stabilised(cost, x, failed, self.model),
                        "depth_m": _depth(cm, X),
                        "latency_ms_p50": float(np.median(lat)) if lat.size else None,
                        "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else None,
                        "cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - t0})
        return out


def _depth(cm, X) -> float:
    """Deepest penetration of any contact point over the states ``X`` (m, 0 if none)."""
    return float(max(0.0, -min((cm.gaps(x).min(initial=np.inf) for x in X), default=0.0)))


def check_engine(engine: str, model: str = "cartpole",
                 mujoco: MujocoOptions = MujocoOptions()) -> None:
    """Refuse an unknown engine, or MuJoCo when it is not installed (EngineUnavailable), before
    any run starts."""
    plant(model_by_name(model)[0], engine, mujoco=mujoco)


def check_cells(cells, size: int) -> tuple[int, ...] | None:
    """Grid indices (row-major) in increasing order, each once; None stands for every cell."""
    if cells is None:
        return None
    out = []
    for c in cells:
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or not 0 <= c < size:
            raise InputError(f"grid cell {c!r} is not an index of the grid's {size} cells "
                             f"(0 to {size - 1}, row-major)")
        out.append(int(c))
    if not out:
        raise InputError("no grid cell given")
    return tuple(sorted(set(out)))


def evaluate_grid(nets: dict, controllers=CONTROLLERS, grid: int | None = None,
                  seconds: float = 4.0, pool=None, model: str = "cartpole", engine: str = "lcp",
                  mujoco: MujocoOptions = MujocoOptions(), cells=None,
                  onestep_time_limit: float | None = None, env: tuple = ()) -> dict[str, list[dict]]:
    """Every controller on the model's grid (``grid`` cells per axis instead of the model
    file's; only the row-major indices ``cells`` if given) on ``engine`` in the environment
    ``env`` (``(parameter, value)`` pairs, :func:`.collect.model_by_name`; nets of a varied run
    come conditioned on it, ``nets.at_env``); runs per controller in grid order."""
    check_engine(engine, model, mujoco)
    check_controllers(controllers, nets)
    X = grid_states(model, grid)
    idx = check_cells(cells, len(X)) or tuple(range(len(X)))
    chunk = grid_axes(model, grid).counts[1]
    tasks = [EvalTask(f"{c}/{s}", c, nets, tuple(tuple(X[i]) for i in idx[s:s + chunk]),
                      idx[s:s + chunk], seconds, model, engine, mujoco, onestep_time_limit, env)
             for c in controllers for s in range(0, len(idx), chunk)]
    pool = pool or LocalPool(2)
    runs = {c: {} for c in controllers}
    for _, res in pool.run(tasks):
        for r in res:
            runs[r["controller"]][r["index"]] = r
    return {c: [runs[c][i] for i in idx] for c in controllers}


def summarise(runs: dict[str, list[dict]]) -> dict:
    out = {}
    for c, rs in runs.items():
        costs = np.array([r["cost"] for r in rs])
        stab = np.array([r["stabilised"] for r in rs])
        out[c] = {"stabilised": int(stab.sum()), "runs": len(rs),
                  "mean_cost": float(costs.mean()), "median_cost": float(np.median(costs)),
                  "mean_cost_stabilised": float(costs[stab].mean()) if stab.any() else None,
                  "failed": int(sum(bool(r["failed"]) for r in rs)),
                  "max_depth_m": float(max(r.get("depth_m", 0.0) for r in rs))}
        if all("cpu_s" in r for r in rs):
            out[c] |= {"cpu_seconds": float(sum(r["cpu_s"] for r in rs)),
                       "run_wall_seconds": float(sum(r["wall_s"] for r in rs))}
    return out


def dataset_stats(samples, run_events: list[dict], workers_hint: int | None = None) -> dict:
    """Sample quality (thesis Fig. 5-5 numbers) and collection rate of a run."""
    gaps = np.array([s.gap for s in samples if s.usable])
    times = np.array([s.solve_time for s in samples if np.isfinite(s.solve_time)])
    backends = sorted({s.backend for s in samples})
    starts = [e for e in run_events if e.get("event") == "start"]
    wall = _wall_seconds(run_events)
    workers = workers_hint or _workers(starts)
    return {"samples": len(samples), "usable": int(gaps.size),
            "within_1pct": float(np.mean(gaps <= 0.01)) if gaps.size else None,
            "median_gap": float(np.median(gaps)) if gaps.size else None,
            "median_solve_time": float(np.median(times)) if times.size else None,
            "check_failed": sum(s.status == "check_failed" for s in samples),
            "backends": backends, "wall_minutes": wall / 60.0, "workers": workers,
            "samples_per_hour_per_core": (len(samples) / (wall / 3600.0) / workers
                                          if wall > 0 and workers else None)}


def _wall_seconds(events) -> float:
    """Summed length of the run's collection sessions: each from its start event to its stop
    event, or, for a killed session, to its last event before the next start."""
    total, t0, last = 0.0, None, None
    for e in events:
        kind = e.get("event")
        if kind == "start":
            if t0 is not None:  # the previous session was killed
                total += last - t0
            t0 = last = e["time"]
        elif t0 is not None:
            last = e["time"]
            if kind == "stop":
                total += last - t0
                t0 = last = None
    return total + (last - t0 if t0 is not None else 0.0)


def _workers(starts) -> int | None:
    for e in starts:
        desc = e.get("executor", "")
        if "worker" in desc:
            return int(desc.split(",")[1].split()[0])
        if "CPUs" in desc:
            return int(desc.split("(")[1].split()[0])
    return None


@dataclass(frozen=True)
class Evaluation:
    """What :func:`evaluate_run` / :func:`evaluate_model` wrote to ``eval.json`` and the data
    of its figures."""

    report: dict  # {"summary": ..., "runs": ...}
    figures: EvalFigures | None  # None when figures were not asked for


def recovery_state(model) -> np.ndarray | None:
    """The start of the model file's animated run (nominal state with its ``recovery``
    velocities), or None when it declares none."""
    rule = protocol(model)
    if not rule.recovery:
        return None
    cm = _model(model)
    x = np.array(cm.x_star, float)
    for s, v in rule.recovery:
        x[cm.state_names.index(s)] = v
    return x


def _grids(model: str, nets: dict, controllers, grid, seconds, pool, engines, mujoco, cells,
           onestep_time_limit) -> tuple[dict, dict]:
    """Every engine's grid and the summary beside them (module doc, :func:`evaluate_run`)."""
    axes = grid_axes(model, grid)
    summary = {"model": model, "axes": list(axes.names), "grid": list(axes.counts),
               "seconds": seconds, "cells": None if cells is None else len(cells),
               "onestep_time_limit": onestep_time_limit, "engines": {}}
    grids = {}
    for e in engines:
        t0 = time.perf_counter()
        grids[e] = evaluate_grid(nets, controllers, grid, seconds, pool, model, e, mujoco, cells,
                                 onestep_time_limit)
        summary["engines"][e] = {"controllers": summarise(grids[e]),
                                 "wall_seconds": time.perf_counter() - t0}
    if "mujoco" in grids:
        summary["engines"]["mujoco"]["options"] = asdict(mujoco)
    if "lcp" in grids:
        summary["controllers"] = summary["engines"]["lcp"]["controllers"]
    overlay = capture_overlay(_model(model), axes, grids)
    if overlay is not None:
        summary["capture"] = capture_counts(overlay, grids)
    return grids, summary


def _prepare(model: str, nets: dict, controllers, engines, mujoco, grid, cells):
    """Every check of an evaluation's inputs, before any run: engines, controllers, the grid."""
    engines = tuple(dict.fromkeys(engines))
    if not engines:
        raise InputError("no engine to evaluate on")
    protocol(model)
    for e in engines:
        check_engine(e, model, mujoco)
    check_controllers(controllers, nets)
    cells = check_cells(cells, grid_axes(model, grid).size)
    return engines, cells


def _animated(model: str, controllers, nets, onestep_time_limit):
    """The controller of the animated run: LVIS when evaluated, else the first one."""
    name = "LVIS" if "LVIS" in controllers else controllers[0]
    cm, L = model_by_name(model)
    return name, make_controller(name, cm, L, nets, onestep_time_limit)


def evaluate_model(model: str, out, controllers=BASELINES_WITHOUT_NETS, grid: int | None = None,
                   workers: int = 2, seconds: float = 4.0, figures: bool = True,
                   engines=("lcp",), mujoco: MujocoOptions = MujocoOptions(), cells=None,
                   onestep_time_limit: float | None = None) -> Evaluation:
    """The grid evaluation of controllers that need no trained net
    (:data:`BASELINES_WITHOUT_NETS`) on ``model``, written to ``out/eval.json`` as
    :func:`evaluate_run` writes it, and the data of its figures."""
    controllers = list(dict.fromkeys(controllers))
    engines, cells = _prepare(model, {}, controllers, engines, mujoco, grid, cells)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pool = LocalPool(workers)
    try:
        grids, summary = _grids(model, {}, controllers, grid, seconds, pool, engines, mujoco,
                                cells, onestep_time_limit)
    finally:
        pool.close()
    report = {"summary": summary} | {runs_key(e): r for e, r in grids.items()}
    write_report(out / "eval.json", report)
    data = grid_figures(_model(model), grid_axes(model, grid), grids,
                        _animated(model, controllers, {}, onestep_time_limit),
                        recovery_state(model)) if figures else None
    return Evaluation(report, data)


def run_controllers(nets: dict, mirrored: bool = False, controllers=None) -> list[str]:
    """The controllers of a run's evaluation: ``controllers``, or :data:`CONTROLLERS` and the
    one-bound nets ``nets`` holds; LVIS on the mirror-averaged cost added with ``mirrored``."""
    if controllers is None:
        controllers = list(CONTROLLERS) + [b for b, k in BASELINES.items() if k in nets]
    return list(dict.fromkeys([*controllers, *([MIRRORED] if mirrored else [])]))


def evaluate_run(run_path, out, grid: int | None = None, workers: int = 2, seconds: float = 4.0,
                 slice_samples: int = 9, figures: bool = True, mirrored: bool = False,
                 engines=("lcp",), mujoco: MujocoOptions = MujocoOptions(), controllers=None,
                 cells=None, onestep_time_limit: float | None = None) -> Evaluation:
    """Grid evaluation of the nets of the run directory ``run_path`` (a shipped run's is
    ``shipped.resolve(name)``) on each of ``engines``, its dataset statistics, written to
    ``out/eval.json``, and the data of its figures. ``controllers`` default to the run's
    (:data:`CONTROLLERS`, the one-bound baselines it trained, LVIS on the mirror-averaged cost
    with ``mirrored``). The LCP simulator's grid is the report's ``runs`` and its summary's
    ``controllers``; another engine's is ``runs_<engine>``; the summary's ``engines`` holds
    every engine's per-controller summary side by side, and ``capture`` (models with feet)
    the capture region's share and the stabilised runs inside and outside it."""
    from .run import RunDir
    run = RunDir(run_path)
    model = run.config.model
    nets = run.nets()
    controllers = run_controllers(nets, mirrored, controllers)
    engines, cells = _prepare(model, nets, controllers, engines, mujoco, grid, cells)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pool = LocalPool(workers)
    try:
        grids, summary = _grids(model, nets, controllers, grid, seconds, pool, engines, mujoco,
                                cells, onestep_time_limit)
        samples = run.dataset.samples()
        events = run.events()
        summary |= {"dataset": dataset_stats(samples, events), "training": _training(events)}
        report = {"summary": summary} | {runs_key(e): r for e, r in grids.items()}
        write_report(out / "eval.json", report)  # the grid is kept even if a figure fails
        data = figure_data(run, grids, nets, samples, events, grid_axes(model, grid),
                           slice_samples, pool, _animated(model, controllers, nets,
                                                          onestep_time_limit),
                           recovery_state(model)) if figures else None
    finally:
        pool.close()
    return Evaluation(report, data)


def runs_key(engine: str) -> str:
    """Where ``eval.json`` keeps an engine's runs: ``runs`` for the LCP simulator."""
    return "runs" if engine == "lcp" else f"runs_{engine}"


def write_report(path: Path, report: dict) -> None:
    """``report`` as JSON at ``path``, replaced in one step (a reader never sees half a file)."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, indent=1, default=_num))
    tmp.replace(path)


def _training(events) -> dict:
    tr = [e for e in events if e.get("event") == "train"]
    return {"rounds": len(tr), "samples": tr[-1]["samples"] if tr else 0,
            "seconds": float(sum(e.get("seconds", 0.0) for e in tr)),
            "final_losses": {k: {"train": v["train"], "val": v["val"]}
                             for k, v in tr[-1]["losses"].items()} if tr else {}}


def _num(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(type(v))
