"""``bench.bnb --workload``: the MIQPs LVIS solves, on the states LVIS visits (issue 22).

States are drawn at benchmark time, like DAgger's (thesis 5.3.5): a rollout starts from the
nominal state pushed by a velocity picked from the thesis' evaluation grid (cart-pole: cart
``linspace(-8, 8, 11)`` x pole ``linspace(-pi, pi, 11)``; humanoid: base lateral
``linspace(-1.5, 1.5, 15)`` x angular ``linspace(-pi, pi, 15)``), runs on the re-linearised
plant at the MPC step under one controller -- LQR, the shipped cart-pole run's LVIS net
(``contactmip.lvis.shipped``), or a coin flip between the two at each step as DAgger flips
between expert and net -- until ``steps`` steps, ``|theta| > pi/4`` or a failure, and one of its
visited states, picked uniformly, is the instance. The humanoid has LQR rollouts only: the
shipped net is the cart-pole's and the one-step mode enumeration takes one input.

Each instance (eq. 5.4 from that state, ``contactmip.lvis.trajopt``) is solved by every
available back-end cold and warm (the cheaper of the LQR and net rollouts on the optimiser's own
model, as ``contactmip.lvis.sample`` does), 3 s, 1 % gap (SCIP and bnb on their CPU clocks,
``contactmip.mip.clock_settings``; Gurobi wall clock), and once more stopped after the root node
(the root bound). ``mode_rows`` (``--mode-rows on|off``) builds the MIQPs with or without
``add_horizon``'s contact-mode rows (default: ``lvis.trajopt.mode_rows_default``); the
variable bounds are the model's sample default (``SampleConfig.for_model(cm).bounds``). Every
incumbent is re-checked (``Result.check``). The seed is fresh every run
and printed (``--seed S`` repeats one): every run's instances are held out from any tuning.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from contactmip.contact import ContactError, LCPFailure, Simulator
from contactmip.mip import BackendUnavailable, backend_available, clock_settings, solve
from contactmip.outcome import relative_gap

GAP = 0.01
LIMIT = 3.0
CDF_LEVELS = (0.01, 0.05, 0.10, 0.25, 0.50, 1.0)
SOLVERS = ("bnb", "scip", "gurobi")
STARTS = ("cold", "warm")
# counts per suite: default run (about 10 minutes on 2 loaded cores), --quick (about 3)
COUNTS = {"cartpole": (10, 3), "cartpole-frictionless": (10, 3), "humanoid": (6, 2)}
ROOT_SETTINGS = {"bnb": {"node_limit": 1}, "scip": {"params": {"limits/nodes": 1}},
                 "gurobi": {"NodeLimit": 1}}


@dataclass
class Suite:
    name: str
    cm: object
    lqr: object
    pushes: np.ndarray  # (k, 2) velocity pushes of the evaluation grid
    push_index: tuple[int, int]  # velocity coordinates the push sets
    theta: int  # coordinate of the tilt whose |.| > pi/4 ends a rollout
    steps: int
    net: object = None  # the LVIS controller of the shipped net (None: LQR only)
    controllers: tuple[str, ...] = ("lqr",)

    def warm_controllers(self) -> dict:
        """What ``lvis.sample`` simulates for its warm start: LQR and the learned controller."""
        return {"lqr": self.lqr, **({"learned": self.net} if self.net is not None else {})}


@dataclass
class Instance:
    suite: str
    x0: np.ndarray
    meta: dict
    trajopt: object
    std: object
    warm_start: object
    warm_name: str
    warm_costs: dict = field(default_factory=dict)


@lru_cache(maxsize=1)
def shipped_nets() -> dict:
    from contactmip.lvis import shipped
    from contactmip.lvis.run import RunDir
    return RunDir(shipped.resolve("cartpole")).nets()


def grid(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-major pairs of the two velocity axes of an evaluation grid."""
    return np.array([(x, y) for x in a for y in b])


def make_suite(name: str) -> Suite:
    from contactmip.contact import CartPoleConfig, HumanoidConfig, cartpole, humanoid, lqr
    from contactmip.lvis.controllers import lvis_controller

    if name == "humanoid":
        cm = humanoid(HumanoidConfig())
        j = cm.robot.joint_index
        g = grid(np.linspace(-1.5, 1.5, 15), np.linspace(-np.pi, np.pi, 15))
        return Suite(name, cm, lqr(cm), g, (cm.n + j("base_y"), cm.n + j("base_theta")),
                     j("base_theta"), steps=25)
    # the cart-pole's friction is its walls' mu: the URDF's 0.5, or 0 (CartPoleConfig.frictionless)
    frictionless = name == "cartpole-frictionless"
    cm = cartpole(CartPoleConfig.frictionless() if frictionless else CartPoleConfig())
    g = grid(np.linspace(-8, 8, 11), np.linspace(-np.pi, np.pi, 11))
    return Suite(name, cm, lqr(cm), g, (2, 3), 1, steps=100,
                 net=lvis_controller(cm, shipped_nets()["cost"]),
                 controllers=("lqr", "net", "coin"))


def rollout_state(suite: Suite, rng: np.random.Generator) -> tuple[np.ndarray, dict]:
    """One visited state of one rollout (module doc) and how it was reached."""
    from contactmip.lvis.errors import NoContactModeError

    cm = suite.cm
    k = int(rng.integers(len(suite.pushes)))
    x = cm.x_star.copy()
    x[list(suite.push_index)] += suite.pushes[k]
    ctrl = suite.controllers[int(rng.integers(len(suite.controllers)))]
    plant = Simulator(cm, dt=cm.dt, relinearize=True)
    visited = [x]
    for _ in range(suite.steps):
        use_net = ctrl == "net" or (ctrl == "coin" and rng.random() < 0.5)
        try:
            u = suite.net(x) if use_net else suite.lqr(x)
            x = plant.step(x, cm.clip_input(u), check_penetration=False).x_next
        except (ContactError, LCPFailure, NoContactModeError):
            break
        if abs(x[suite.theta]) > np.pi / 4 or (cm.gaps(x) < -cm.penetration_tol).any():
            break
        visited.append(x)
    step = int(rng.integers(len(visited)))
    return visited[step], {"push": suite.pushes[k].tolist(), "controller": ctrl, "step": step,
                           "rollout_steps": len(visited) - 1}


def draw(suite: Suite, rng: np.random.Generator, mode_rows: bool | None = None) -> Instance:
    """A fresh instance of ``suite``: a rollout state, its MIQP and its warm start."""
    from contactmip.lvis.sample import SampleConfig, warm_start
    from contactmip.lvis.trajopt import build_trajopt

    bounds = SampleConfig.for_model(suite.cm).bounds  # the MIQP as LVIS's samples build it
    while True:
        x0, meta = rollout_state(suite, rng)
        try:
            to = build_trajopt(suite.cm, x0, lqr_ctrl=suite.lqr, mode_rows=mode_rows,
                               bounds=bounds)
        except ContactError:  # a state outside the MIQP's own bounds: draw again
            continue
        name, ws, _, costs = warm_start(to, suite.warm_controllers())
        return Instance(suite.name, x0, meta, to, to.model.compile(), ws, name or "",
                        {k: float(v) for k, v in costs.items()})


def settings_for(backend: str, extra: dict | None = None) -> dict:
    """SCIP and bnb on their CPU clocks (the machine is shared); others as they are."""
    s = dict(extra or {})
    if backend in ("scip", "bnb"):
        clock = clock_settings(backend, "cpu")
        s = {**clock, **s, "params": {**clock.get("params", {}), **s.get("params", {})}}
        if not s["params"]:
            del s["params"]
    return s


def run(std, backend: str, warm, limit: float = LIMIT, extra: dict | None = None) -> dict:
    """One solve, summarised: status, gap, bounds, nodes, wall and CPU seconds, bnb's stats."""
    c0, t0 = time.process_time(), time.perf_counter()
    try:
        r = solve(std, backend, gap=GAP, time_limit=limit, warm_start=warm,
                  settings=settings_for(backend, extra))
    except BackendUnavailable as err:
        return {"skipped": str(err)}
    gap = r.gap
    if backend != "scip" and r.time > limit and r.trace:  # overran its wall-clock limit:
        # the anytime trace at the limit (SCIP's limit and trace are on its CPU clock)
        before = [(bd, ob) for t, bd, ob in r.trace if t <= limit]
        gap = relative_gap(*before[-1][::-1]) if before else np.inf
    out = {"status": r.status, "gap": gap, "gap_at_stop": r.gap, "objective": r.objective,
           "bound": r.bound,
           "nodes": r.nodes, "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0,
           "check_ok": r.check(tol=1e-4).ok, "warm_start": r.warm_start}
    if backend == "bnb":
        out["stats"] = {k: v for k, v in r.stats.items() if not isinstance(v, str)}
    else:
        out["build_time"] = r.stats.get("build_time", np.nan)
    return out


def solve_instance(inst: Instance, solvers) -> dict:
    row = {"x0": inst.x0.tolist(), **inst.meta, "warm_name": inst.warm_name,
           "warm_costs": inst.warm_costs}
    for b in solvers:
        row[b] = {}
        for start in STARTS:
            ws = inst.warm_start if start == "warm" else None
            row[b][start] = run(inst.std, b, ws)
            if "skipped" in row[b][start]:
                break
        if "skipped" not in row[b]["cold"]:
            row[b]["root"] = run(inst.std, b, None, extra=ROOT_SETTINGS[b])
    objs = [row[b][s]["objective"] for b in solvers for s in STARTS
            if s in row[b] and "objective" in row[b][s]]
    # a simulated rollout is a feasible point too (thesis 5.3.2)
    row["best_objective"] = float(min([*objs, *inst.warm_costs.values()]))
    return row


def warm_up(solvers, suite: Suite, rng, mode_rows: bool | None = None) -> None:
    """One untimed solve per back-end (compiled kernels, licence, plug-ins load once)."""
    inst = draw(suite, rng, mode_rows)
    for b in solvers:
        run(inst.std, b, inst.warm_start, limit=2.0)


def summarise(rows: list[dict], solvers) -> dict:
    out = {}
    for b in solvers:
        for start in STARTS:
            res = [(r[b][start], r) for r in rows if "gap" in r[b].get(start, {})]
            if not res:
                continue
            gaps = np.array([x["gap"] for x, _ in res])
            s = {"instances": len(res), "median_gap": float(np.median(gaps)),
                 **{f"le_{lvl:g}": float(np.mean(gaps <= lvl)) for lvl in CDF_LEVELS},
                 "no_incumbent": int(sum(not np.isfinite(x["objective"]) for x, _ in res)),
                 "check_failures": int(sum(not x["check_ok"] for x, _ in res)),
                 "median_wall": float(np.median([x["wall"] for x, _ in res])),
                 "median_cpu": float(np.median([x["cpu"] for x, _ in res])),
                 "nodes_per_cpu_s": float(np.median([x["nodes"] / max(x["cpu"], 1e-9)
                                                     for x, _ in res]))}
            roots = [r[b]["root"]["bound"] / r["best_objective"] for _, r in res
                     if "root" in r[b] and "bound" in r[b]["root"] and r["best_objective"] > 0
                     and np.isfinite(r["best_objective"])]
            s["root_over_best"] = float(np.median(roots)) if roots else np.nan
            incs = [x["objective"] / r["best_objective"] for x, r in res
                    if np.isfinite(x["objective"]) and r["best_objective"] > 0]
            s["inc_over_best"] = float(np.median(incs)) if incs else np.nan
            if b == "bnb":
                s.update(time_split([x["stats"] for x, _ in res]))
            else:
                s["build_share"] = float(sum(x["build_time"] for x, _ in res)
                                         / max(sum(x["wall"] for x, _ in res), 1e-9))
            out[f"{b}/{start}"] = s
    return out


def time_split(stats: list[dict]) -> dict:
    """Where bnb's time goes, summed over the runs: node QP engine, HiGHS (with Clarabel, its
    fallback), propagation, rest; the heuristics' share overlaps the first two (their QPs are
    node QPs)."""
    tot = {k: sum(s.get(k, 0.0) for s in stats) for k in stats[0]}
    total = max(tot["total_time"], 1e-12)
    second = tot["farkas_time"] + tot["highs_qp_time"] + tot["clarabel_qp_time"]
    qp = tot["qp_time"] + second
    return {"ms_per_node_qp": 1e3 * tot["qp_time"] / max(tot["qp"], 1),
            "share_node_qp": tot["qp_time"] / total,
            "share_highs": second / total,
            "share_propagate": tot["propagate_time"] / total,
            "share_heuristic": tot["heuristic_time"] / total,
            "share_other": max(1.0 - (qp + tot["propagate_time"]) / total, 0.0)}


def workload(seed: int, quick: bool, suites=tuple(COUNTS), counts: dict | None = None,
             mode_rows: bool | None = None) -> dict:
    """Every suite's instances (fresh from ``seed``), solved by every available back-end."""
    solvers = [b for b in SOLVERS if backend_available(b)]
    out = {"seed": seed, "quick": quick, "limit": LIMIT, "gap": GAP, "solvers": solvers,
           "mode_rows": mode_rows, "cdf_levels": list(CDF_LEVELS), "suites": {}}
    for k, name in enumerate(suites):
        suite = make_suite(name)
        rng = np.random.default_rng([seed, k])
        count = (counts or {}).get(name) or COUNTS[name][1 if quick else 0]
        warm_up(solvers, suite, np.random.default_rng([seed, k, 1]), mode_rows)
        rows, t0 = [], time.perf_counter()
        for i in range(count):
            inst = draw(suite, rng, mode_rows)
            rows.append(solve_instance(inst, solvers))
            g = {b: round(rows[-1][b]["warm"].get("gap", np.nan), 3) for b in solvers
                 if "warm" in rows[-1][b]}
            print(f"{name} {i}: step {inst.meta['step']} ({inst.meta['controller']}), warm "
                  f"{inst.warm_name or '-'}, gap after {LIMIT:g} s warm {g}", flush=True)
        std = inst.std
        out["suites"][name] = {
            "size": {"rows": std.m, "columns": std.n, "binaries": int(std.integer.sum())},
            "seconds": time.perf_counter() - t0, "summary": summarise(rows, solvers), "rows": rows}
    return out


def print_workload(w: dict) -> None:
    from bench.report import print_table
    for name, s in w["suites"].items():
        size = s["size"]
        table = [{"solver": k, **v} for k, v in s["summary"].items()]
        cdf = [f"le_{lvl:g}" for lvl in w["cdf_levels"]]
        print_table(table, ["solver", "instances", *cdf, "median_gap", "root_over_best",
                            "inc_over_best", "nodes_per_cpu_s", "median_wall", "median_cpu",
                            "no_incumbent", "check_failures"],
                    f"{name} ({size['rows']} rows, {size['columns']} columns, {size['binaries']} "
                    f"binaries), gap after {w['limit']:g} s as a CDF (share of instances with gap "
                    f"<= level; thesis Fig. 5-5), seed {w['seed']}"
                    + {True: ", contact-mode rows", False: ", no contact-mode rows"}.get(w.get("mode_rows"), ""))
        bnb = [{"solver": k, **v} for k, v in s["summary"].items() if k.startswith("bnb")]
        if bnb:
            print_table(bnb, ["solver", "ms_per_node_qp", "share_node_qp", "share_highs",
                              "share_propagate", "share_heuristic", "share_other"],
                        f"{name}: where bnb's time goes")
        other = [{"solver": k, "build_share": v["build_share"]} for k, v in s["summary"].items()
                 if "build_share" in v]
        if other:
            print_table(other, ["solver", "build_share"],
                        f"{name}: share of the other back-ends' time spent building their model")


def sample_configs(reference: float) -> dict:
    """``--restrict``'s configurations of ``lvis.sample.solve_sample``: both back-ends at 3 s with
    and without the restrictions of ``lvis.restrict`` (two shares of the limit for bnb), and
    the ``reference``-second run whose incumbent enters "best". All on the wall clock: the
    process runs prioritised (``bench/README.md``), so wall and CPU seconds agree and bnb, which
    limits wall-clock time only, and SCIP get the same time."""
    from contactmip.lvis.sample import SampleConfig

    return {"scip": SampleConfig(), "bnb": SampleConfig(backend="bnb"),
            "scip+restrict": SampleConfig(restrict="all"),
            "bnb+restrict": SampleConfig(backend="bnb", restrict="all"),
            "bnb+restrict/0.5": SampleConfig(backend="bnb", restrict="all", restrict_share=0.5),
            f"scip+restrict/{reference:g}s": SampleConfig(restrict="all", time_limit=reference,
                                                          restrict_share=0.05)}


def sample_run(inst: Instance, cfg) -> dict:
    """One ``solve_sample``, summarised, with its wall and CPU seconds."""
    from contactmip.lvis.sample import solve_sample

    c0, t0 = time.process_time(), time.perf_counter()
    r = solve_sample(inst.trajopt, inst.warm_start, cfg)
    return {"objective": r.objective, "bound": r.bound, "gap": r.gap, "status": r.status,
            "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, "nodes": r.nodes,
            "from": r.stats.get("incumbent_from", "search"),
            "restrictions": r.stats.get("restrictions", []), "check_ok": r.check(tol=1e-4).ok}


def autogroup() -> str:
    """This process's scheduling group and its nice value (Linux; "" elsewhere)."""
    try:
        with open("/proc/self/autogroup") as f:
            return f.read().strip()
    except OSError:
        return ""


def heuristics(seed: int, suites=tuple(COUNTS), count: int = 4, reference: float = 60.0) -> dict:
    """``--restrict``: the sample's solve path (``lvis.sample.solve_sample``) under every
    configuration of :func:`sample_configs`, on the same fresh instances per suite, against the
    best incumbent of any run or rollout (the ``reference``-second run included)."""
    from contactmip.lvis.sample import SampleConfig

    configs = sample_configs(reference)
    out = {"seed": seed, "reference": reference, "cdf_levels": list(CDF_LEVELS),
           "env": {"cpus": os.cpu_count(), "loadavg_start": os.getloadavg(),
                   "autogroup_start": autogroup()}, "suites": {}}
    for k, name in enumerate(suites):
        suite = make_suite(name)
        warm = draw(suite, np.random.default_rng([seed, 100 + k, 1]))
        for b in ("scip", "bnb"):  # untimed: compiled kernels and plug-ins load once
            sample_run(warm, configs[b])
        rng = np.random.default_rng([seed, 100 + k])
        rows = []
        for i in range(count):
            inst = draw(suite, rng)
            row = {"x0": inst.x0.tolist(), **inst.meta, "warm_costs": inst.warm_costs}
            for label, cfg in configs.items():
                row[label] = sample_run(inst, cfg)
            row["best"] = float(min([row[c]["objective"] for c in configs]
                                    + list(inst.warm_costs.values())))
            rows.append(row)
            print(f"{name} {i}: best {row['best']:.5g}; " + ", ".join(
                f"{c} {row[c]['objective']:.4g}/{row[c]['bound']:.4g}" for c in configs),
                flush=True)
        default = SampleConfig.for_model(suite.cm)
        out["suites"][name] = {"rows": rows, "model_default": next(
            (c for c, cfg in configs.items() if cfg == default), str(default.to_dict())),
            "summary": {c: sample_summary(rows, c) for c in configs}}
    out["env"].update(loadavg_end=os.getloadavg(), autogroup_end=autogroup())
    return out


def sample_summary(rows: list[dict], c: str) -> dict:
    """Per configuration: the gap CDF, bound / best and incumbent / best, times, failures."""
    gaps = np.array([r[c]["gap"] for r in rows])
    fin = [r for r in rows if np.isfinite(r["best"]) and r["best"] > 0]

    def ratio(key: str) -> float:
        return float(np.median([r[c][key] / r["best"] for r in fin])) if fin else np.nan
    return {"instances": len(rows), **{f"le_{lvl:g}": float(np.mean(gaps <= lvl))
                                       for lvl in CDF_LEVELS},
            "median_gap": float(np.median(gaps)), "bound_over_best": ratio("bound"),
            "inc_over_best": ratio("objective"),
            "within_5pct_of_best": float(np.mean([r[c]["objective"] <= 1.05 * r["best"]
                                                  for r in rows])),
            "median_wall": float(np.median([r[c]["wall"] for r in rows])),
            "cpu_over_wall": float(sum(r[c]["cpu"] for r in rows)
                                   / max(sum(r[c]["wall"] for r in rows), 1e-9)),
            "no_incumbent": int(sum(not np.isfinite(r[c]["objective"]) for r in rows)),
            "check_failures": int(sum(not r[c]["check_ok"] for r in rows))}


def print_heuristics(h: dict) -> None:
    from bench.report import print_table
    cdf = [f"le_{lvl:g}" for lvl in h["cdf_levels"]]
    for name, s in h["suites"].items():
        print_table([{"config": c, **v} for c, v in s["summary"].items()],
                    ["config", "instances", *cdf, "median_gap", "bound_over_best",
                     "inc_over_best", "within_5pct_of_best", "median_wall", "cpu_over_wall",
                     "no_incumbent", "check_failures"],
                    f"{name}: lvis.sample.solve_sample, gap CDF after 3 s; bound and incumbent "
                    f"/ best of any run ({h['reference']:g} s included); seed {h['seed']}, "
                    f"{h['env']['autogroup_start']}")
        print(f"{name}: model default (SampleConfig.for_model) {s['model_default']}")
