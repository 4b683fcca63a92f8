"""The evaluation protocol of thesis 5.4.1 and the summary of a run.

Each controller runs ``seconds`` (4 s) from the centred upright state with initial cart velocity
``linspace(-8, 8, grid)`` x pole velocity ``linspace(-pi, pi, grid)`` (121 runs for grid 11), at
100 Hz on a plant (``engine``): ``"lcp"``, the re-linearised LCP simulator the optimiser's model
comes from (the LCS rebuilt at every state), or ``"mujoco"``, MuJoCo's soft contact
(:class:`~contactmip.contact.MujocoSimulator` with the stated
:class:`~contactmip.contact.MujocoOptions`, its own timesteps inside each controller period),
the independent check the thesis makes by evaluating its humanoid in a simulator other than its
training model (5.4.2). The score of a run is its accumulated running cost
``sum dt (x'Qx + u'Ru)``; a run is *stabilised* when that cost is below 100 (the original's
threshold for the cart-pole) and it ends near upright (``|theta| <= 0.1 rad``,
``|thetadot| <= 0.5 rad/s``), on either plant. A run whose plant step or controller fails is not
stabilised and keeps the cost accumulated until then (``failed`` says why); in MuJoCo a produced
state that is not finite, a step on which MuJoCo warns (it diverged), or a contact deeper than
the LCP simulator's ``max_penetration`` is such a failure.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from contactmip.contact import (ContactError, LCPFailure, MujocoOptions, MujocoSimulator,
                                SimulationError, Simulator)
from contactmip.errors import InputError

from .collect import LocalPool, model_by_name
from .controllers import PolicyController, lvis_controller, mpc_lqr_controller
from .errors import NoContactModeError
from .figure_data import EvalFigures, figure_data
from .nets import MirrorAveraged, NumpyMLP

STABLE_COST = 100.0  # cart-pole threshold of the original's heatmaps
UPRIGHT = (0.1, 0.5)  # |theta| [rad], |thetadot| [rad/s] at the end of a stabilised run
CONTROLLERS = ("LVIS", "MPC + LQR", "policy net")
BASELINES = {"upper-bound only": "upper", "lower-bound only": "lower"}
MIRRORED = "LVIS (mirror-averaged)"  # LVIS on the even part of the learned cost
ENGINES = ("lcp", "mujoco")  # the plants of an evaluation (module doc)


def grid_states(cm, grid: int = 11) -> np.ndarray:
    """Initial states of the grid, row-major over (cart velocity, pole velocity)."""
    xd, td = np.linspace(-8, 8, grid), np.linspace(-np.pi, np.pi, grid)
    X = np.zeros((grid * grid, cm.nx))
    X[:, 2] = np.repeat(xd, grid)
    X[:, 3] = np.tile(td, grid)
    return X


def make_controller(name: str, cm, L, nets: dict[str, NumpyMLP]):
    """A controller of the evaluation by its display name."""
    if name == "LVIS":
        return lvis_controller(cm, nets["cost"])
    if name == "MPC + LQR":
        return mpc_lqr_controller(cm, L)
    if name == "policy net":
        return PolicyController(cm, nets["policy"])
    if name == MIRRORED:
        c = lvis_controller(cm, MirrorAveraged(nets["cost"]))
        c.name = name
        return c
    if name in BASELINES:
        c = lvis_controller(cm, nets[BASELINES[name]])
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
        except NoContactModeError as err:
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


def stabilised(cost: float, x, failed: str) -> bool:
    return bool(not failed and cost < STABLE_COST and abs(x[1]) <= UPRIGHT[0]
                and abs(x[3]) <= UPRIGHT[1])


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
    env: tuple = ()  # (parameter, value) pairs of the plant's and controllers' environment

    def run(self) -> list[dict]:
        cm, L = model_by_name(self.model, self.env)
        out = []
        for i, x0 in zip(self.index, self.states):
            ctrl = make_controller(self.controller, cm, L, self.nets)
            cost, x, ticks, failed, X = episode(cm, ctrl, x0, self.seconds, engine=self.engine,
                                                mujoco=self.mujoco)
            lat = np.array(ctrl.latency) * 1e3
            out.append({"controller": self.controller, "index": i, "x0": list(x0),
                        "cost": cost, "final": x.tolist(), "ticks": ticks, "failed": failed,
                        "stabilised": stabilised(cost, x, failed), "depth_m": _depth(cm, X),
                        "latency_ms_p50": float(np.median(lat)) if lat.size else None,
                        "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else None})
        return out


def _depth(cm, X) -> float:
    """Deepest penetration of any contact point over the states ``X`` (m, 0 if none)."""
    return float(max(0.0, -min((cm.gaps(x).min(initial=np.inf) for x in X), default=0.0)))


def check_engine(engine: str, model: str = "cartpole",
                 mujoco: MujocoOptions = MujocoOptions()) -> None:
    """Refuse an unknown engine, or MuJoCo when it is not installed (EngineUnavailable), before
    any run starts."""
    plant(model_by_name(model)[0], engine, mujoco=mujoco)


def evaluate_grid(nets: dict, controllers=CONTROLLERS, grid: int = 11, seconds: float = 4.0,
                  pool=None, model: str = "cartpole", engine: str = "lcp",
                  mujoco: MujocoOptions = MujocoOptions(), env: tuple = ()) -> dict[str, list[dict]]:
    """Every controller on the grid on ``engine`` in the environment ``env`` (``(parameter,
    value)`` pairs, :func:`.collect.model_by_name`; nets of a varied run come conditioned on
    it, ``nets.at_env``); runs per controller in grid order."""
    check_engine(engine, model, mujoco)
    cm, _ = model_by_name(model)
    X = grid_states(cm, grid)
    chunk = grid
    tasks = [EvalTask(f"{c}/{s}", c, nets, tuple(tuple(v) for v in X[s:s + chunk]),
                      tuple(range(s, min(s + chunk, len(X)))), seconds, model, engine, mujoco,
                      env)
             for c in controllers for s in range(0, len(X), chunk)]
    pool = pool or LocalPool(2)
    runs = {c: [None] * len(X) for c in controllers}
    for _, res in pool.run(tasks):
        for r in res:
            runs[r["controller"]][r["index"]] = r
    return runs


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
    """What :func:`evaluate_run` wrote to ``eval.json`` and the data of its figures."""

    report: dict  # {"summary": ..., "runs": ...}
    figures: EvalFigures | None  # None when figures were not asked for


def evaluate_run(run_path, out, grid: int = 11, workers: int = 2, seconds: float = 4.0,
                 slice_samples: int = 9, figures: bool = True, mirrored: bool = False,
                 engines=("lcp",), mujoco: MujocoOptions = MujocoOptions()) -> Evaluation:
    """Grid evaluation of the nets of the run directory ``run_path`` (a shipped run's is
    ``shipped.resolve(name)``) on each of ``engines``, its dataset statistics, written to
    ``out/eval.json``, and the data of its figures. The LCP simulator's grid is the report's
    ``runs`` and its summary's ``controllers``; another engine's is ``runs_<engine>``; the
    summary's ``engines`` holds every engine's per-controller summary side by side."""
    from .run import RunDir
    engines = tuple(dict.fromkeys(engines))
    run = RunDir(run_path)
    for e in engines:
        check_engine(e, run.config.model, mujoco)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    nets = run.nets()
    controllers = (list(CONTROLLERS) + [b for b, k in BASELINES.items() if k in nets]
                   + ([MIRRORED] if mirrored else []))
    pool = LocalPool(workers)
    try:
        grids = {e: evaluate_grid(nets, controllers, grid, seconds, pool, run.config.model, e,
                                  mujoco) for e in engines}
        samples = run.dataset.samples()
        events = run.events()
        summary = {"grid": grid, "seconds": seconds,
                   "engines": {e: {"controllers": summarise(r)} for e, r in grids.items()}}
        if "mujoco" in grids:
            summary["engines"]["mujoco"]["options"] = asdict(mujoco)
        if "lcp" in grids:
            summary["controllers"] = summary["engines"]["lcp"]["controllers"]
        summary |= {"dataset": dataset_stats(samples, events), "training": _training(events)}
        report = {"summary": summary} | {runs_key(e): r for e, r in grids.items()}
        write_report(out / "eval.json", report)  # the grid is kept even if a figure fails
        data = figure_data(run, grids, nets, samples, events, grid, slice_samples, pool) \
            if figures else None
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
