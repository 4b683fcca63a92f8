"""Mixed-integer back-ends and settings on the two problem classes of the thesis.

    python -m bench.mip            # 20 + 20 instances per class, 60 s cap
    python -m bench.mip --quick    # 3 + 3 instances per class, 5 s cap (about 5 minutes)

Per back-end and setting: median time to a proven 1 % gap (cap), fraction within 3 s, median gap
at 3 s (from the anytime trace), and ratios to Gurobi on the instances its pip licence admits,
all in the same run on the same instances with the same warm start. Also: model build and
compile times, and what bound tightening does to big-M and to solve time.

Every class has two sets of instances, reported side by side: "tuned", drawn from ``--seed``
(the instances the SCIP presets were measured on), and "held-out", drawn from a fresh seed
printed at the start and written to the JSON (``--heldout-seed S`` reproduces a run).
"""
from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from bench.report import (HELDOUT, TUNED, add_heldout_arg, heldout_rng, heldout_seed, median,
                          print_table, write_json)
from contactmip.mip import BackendUnavailable, backend_available, solve

from .instances import CLASSES


def gap_at(result, t: float) -> float:
    """Relative gap of the anytime trace at solver time t (inf before both bounds exist)."""
    from contactmip.outcome import relative_gap
    best = (np.inf, -np.inf)
    for tt, lo, up in result.trace:
        if tt > t:
            break
        best = (up, lo)
    if result.status == "optimal" and result.time <= t:
        best = (result.objective, result.bound)
    return relative_gap(*best)


def configs(problem_class: str, quick: bool):
    """(label, backend, settings) to compare; the preset row is what `solve` uses by default."""
    rows = [("scip-default", "scip", {"separating": "default", "heuristics": "default",
                                      "heuristics_with_incumbent": "default"}),
            ("scip-block", "scip", {"epigraph": "block", "separating": "default",
                                    "heuristics": "default", "heuristics_with_incumbent": "default"}),
            ("scip-preset", "scip", {})]
    if quick or problem_class != "footstep":  # the epigraph form matters most for footsteps
        rows = [r for r in rows if r[0] != "scip-block"]
    if backend_available("bnb"):
        rows.append(("bnb", "bnb", {}))
    if backend_available("gurobi"):
        rows.append(("gurobi", "gurobi", {}))
    return rows


def build(name: str, n_instances: int, rng) -> list:
    instances = []
    for _ in range(n_instances):
        inst = CLASSES[name](rng)
        t0 = time.perf_counter()
        inst.std = inst.model.compile()
        inst.compile_time = time.perf_counter() - t0
        instances.append(inst)
    return instances


def run_class(name: str, n_instances: int, cap: float, quick: bool, seed: int,
              heldout: int, stream: int) -> dict:
    """The class's tuned instances (``--seed``) and as many held-out ones, every configuration
    on both sets in turn, so a slow spell of the machine hits both."""
    sets = {TUNED: build(name, n_instances, np.random.default_rng(seed)),
            HELDOUT: build(name, n_instances, heldout_rng(heldout, stream))}
    every = sets[TUNED] + sets[HELDOUT]
    first = every[0].std
    build_ms = median([i.meta["model_ms"] for i in every])
    ws_ms = median([i.meta["warm_start_ms"] for i in every])
    print(f"\n{name}: {n_instances} tuned + {n_instances} held-out instances, {first.n} columns "
          f"({int(first.integer.sum())} binaries), {first.m} rows, {len(first.cones)} cones, "
          f"{first.F.shape[0]} cost squares; model build {build_ms:.1f} ms, compile "
          f"{median([i.compile_time for i in every])*1e3:.1f} ms, warm start {ws_ms:.0f} ms (median)")
    table, per_config = [], {TUNED: {}, HELDOUT: {}}
    for label, backend, settings in configs(name, quick):
        for part, instances in sets.items():
            times, gaps3, nodes, statuses = [], [], [], []
            for k, inst in enumerate(instances):
                try:
                    r = solve(inst.std, backend, time_limit=cap, gap=0.01,
                              warm_start=inst.warm_start, settings=settings)
                except BackendUnavailable:
                    times.append(None), gaps3.append(None), nodes.append(None), statuses.append("n/a")
                    continue
                ok = r.status == "optimal" and r.check(tol=1e-4).ok
                if r.status == "optimal" and not ok:
                    print(f"  ! {label} {part} instance {k}: result fails its check: "
                          f"{r.check(tol=1e-4).failures}")
                times.append(r.time if ok else np.inf)
                gaps3.append(gap_at(r, 3.0))
                nodes.append(r.nodes)
                statuses.append(r.status)
            per_config[part][label] = {"times": times, "gap_at_3s": gaps3, "nodes": nodes,
                                       "status": statuses}
            done = [t for t in times if t is not None]
            table.append({"config": label, "set": part, "admitted": len(done),
                          "within_3s": f"{sum(t <= 3.0 for t in done)}/{len(done)}" if done else "-",
                          "median_t_1pct": median(done) if done else None,
                          "median_gap_3s": median([g for g in gaps3 if g is not None]) if done else None,
                          "median_nodes": median([n for n in nodes if n is not None]) if done else None})
        print(f"  {label}: done")
    for part in sets:
        _ratios([row for row in table if row["set"] == part], per_config[part])
    print_table(table, ["config", "set", "admitted", "within_3s", "median_t_1pct",
                        "ratio_to_gurobi", "median_gap_3s", "median_nodes"],
                f"{name} (cap {cap:g} s, gap 1 %; tuned: --seed {seed}, held-out: seed {heldout})")
    return {"instances": n_instances, "cap": cap, "columns": first.n,
            "binaries": int(first.integer.sum()), "rows": first.m,
            "build_ms": build_ms, "warm_start_ms": ws_ms,
            "compile_ms": median([i.compile_time for i in every]) * 1e3,
            "table": table, "per_instance": per_config,
            "meta": {part: [inst.meta for inst in insts] for part, insts in sets.items()}}


def _ratios(table, per_config):
    """Median time on the instances Gurobi was admitted to, divided by Gurobi's median there."""
    if "gurobi" not in per_config:
        return
    g = per_config["gurobi"]["times"]
    admitted = [k for k, t in enumerate(g) if t is not None]
    if not admitted:
        return
    g_med = median([g[k] for k in admitted])
    for row in table:
        t = per_config[row["config"]]["times"]
        row["ratio_to_gurobi"] = median([t[k] for k in admitted]) / g_med


def tightening_study(name: str, n_instances: int, cap: float, seed: int, heldout: int,
                     stream: int) -> list[dict]:
    """What bound tightening does to big-M and to the preset's solve time, tuned and held-out."""
    make = CLASSES[name]
    rngs = {TUNED: np.random.default_rng(seed + 1), HELDOUT: heldout_rng(heldout, stream, 1)}
    rows = []
    sets = {part: [make(rng) for _ in range(n_instances)] for part, rng in rngs.items()}
    for mode, part in itertools.product(("none", "propagate", "lp"), sets):
        Ms, Mi, ctimes, times = [], [], [], []
        for inst in sets[part]:
            std = inst.model.compile(mode)
            Ms.append(np.median(std.bigm.M) if std.bigm.M.size else 0.0)
            Mi.append(np.median(std.bigm.M_interval) if std.bigm.M.size else 0.0)
            ctimes.append(std.bigm.time)
            r = solve(std, "scip", time_limit=cap, gap=0.01, warm_start=inst.warm_start)
            times.append(r.time if r.status == "optimal" else np.inf)
        rows.append({"tighten": mode, "set": part, "median_M_interval": median(Mi), "median_M": median(Ms),
                     "tighten_ms": median(ctimes) * 1e3, "median_t_1pct": median(times),
                     "within_3s": f"{sum(t <= 3 for t in times)}/{len(times)}"})
    print_table(rows, ["tighten", "set", "median_M_interval", "median_M", "tighten_ms", "median_t_1pct",
                       "within_3s"], f"{name}: bound tightening before big-M (scip preset)")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.mip", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="about 2 minutes")
    ap.add_argument("--instances", type=int, default=None)
    ap.add_argument("--cap", type=float, default=None, help="time limit per solve (s)")
    ap.add_argument("--classes", default=",".join(CLASSES))
    ap.add_argument("--seed", type=int, default=0, help="seed of the tuned instances")
    add_heldout_arg(ap)
    args = ap.parse_args(argv)
    unknown = set(args.classes.split(",")) - set(CLASSES)
    if unknown:
        ap.error(f"unknown classes {sorted(unknown)}; choose from {sorted(CLASSES)}")
    held = heldout_seed(args.heldout_seed)
    n = args.instances or (3 if args.quick else 20)
    cap = args.cap or (5.0 if args.quick else 60.0)
    out = {"quick": args.quick, "seed": args.seed, "heldout_seed": held}
    for name in args.classes.split(","):
        stream = list(CLASSES).index(name)
        out[name] = run_class(name, n, cap, args.quick, args.seed, held, stream)
        if name == "cartpole":
            out[name]["tightening"] = tightening_study(name, max(2, n // 2), cap, args.seed,
                                                       held, stream)
    classes = args.classes.split(",")
    path = write_json("mip" if set(classes) == set(CLASSES) else "mip-" + "-".join(classes), out)
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
