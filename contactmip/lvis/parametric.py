"""The evaluation grid of thesis 5.4.1 at several values of an environment parameter (5.5):
for each value the plant, the one-step problems (LVIS, MPC + LQR) and, for a run that varies
the parameter, the nets' extra input take it; values inside the training range and outside it
(never trained on) side by side. A run that does not vary the parameter is trained at the
model file's value alone: its nets see the state only."""
from __future__ import annotations

from pathlib import Path

from contactmip.contact import MujocoOptions, params

from .collect import LocalPool, model_by_name
from .evaluate import CONTROLLERS, evaluate_grid, runs_key, summarise, write_report
from .nets import at_env


def label(name: str, value: float) -> str:
    return f"{name} = {value:g}"


def trained(cfg, parameter, value: float) -> bool:
    """Whether the run saw ``value``: inside the range it drew from, or the nominal value of
    a parameter it did not vary."""
    if parameter.name in cfg.vary:
        return parameter.low - 1e-12 <= value <= parameter.high + 1e-12
    return abs(value - parameter.nominal) <= 1e-12


def check_values(model: str, name: str, values) -> list[float]:
    """The values as floats, each a usable value of the model's parameter ``name``
    (ParameterError otherwise), refused before any run starts."""
    cm, _ = model_by_name(model)
    vals = [params.check_value(cm, name, v) for v in values]
    for v in vals:
        model_by_name(model, ((name, v),))  # a value that puts the nominal posture in a wall
    return vals


def evaluate_envs(run, nets: dict, name: str, values, grid: int = 11, seconds: float = 4.0,
                  workers: int = 2, controllers=CONTROLLERS, engine: str = "lcp",
                  mujoco: MujocoOptions = MujocoOptions()) -> dict:
    """The grid of every controller at each value of ``name`` (module doc): ``{"summary":
    {"model", "grid", "seconds", "parameter", "environments": [{value, trained, controllers}]},
    "runs_env": {label: {controller: runs}}}``."""
    cfg = run.config
    vals = check_values(cfg.model, name, values)
    cm, _ = model_by_name(cfg.model)
    p = params.parameter(cm, name)
    defaults = cfg.env_defaults()
    pool = LocalPool(workers)
    envs, runs = [], {}
    try:
        for v in vals:
            theta = [v if n == name else defaults[n] for n in cfg.vary]
            r = evaluate_grid(at_env(nets, theta), controllers, grid, seconds, pool, cfg.model,
                              engine, mujoco, env=((name, v),))
            runs[label(name, v)] = r
            envs.append({"value": v, "trained": trained(cfg, p, v),
                         "controllers": summarise(r)})
    finally:
        pool.close()
    summary = {"model": cfg.model, "grid": grid, "seconds": seconds, "engine": engine,
               "parameter": name, "range": [p.low, p.high], "varied": name in cfg.vary,
               "environments": envs}
    return {"summary": summary, f"{runs_key(engine)}_env": runs}


def write(report: dict, out) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_report(out / "eval.json", report)
    return out / "eval.json"


def counts(summary: dict) -> dict:
    """``{controller: [stabilised at each value]}`` of an :func:`evaluate_envs` summary."""
    envs = summary["environments"]
    names = list(envs[0]["controllers"]) if envs else []
    return {c: [int(e["controllers"][c]["stabilised"]) for e in envs] for c in names}


def table(summary: dict) -> str:
    """Stabilised runs per controller (rows) and value (columns), untrained values starred."""
    envs = summary["environments"]
    head = ["controller"] + [f"{e['value']:g}{'' if e['trained'] else '*'}" for e in envs]
    n = summary["grid"] ** 2
    rows = [[c] + [f"{k}/{n}" for k in ks] for c, ks in counts(summary).items()]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(r, widths)) for r in [head, *rows]]
    return "\n".join(lines + [f"{summary['parameter']}; * never trained on"])
