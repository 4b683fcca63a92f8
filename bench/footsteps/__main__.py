"""Footstep MIQCQP benchmark: ``python -m bench.footsteps [--quick] [--levers] [--small]``.

Suite (Fig. 2-2): 20 seeded random stepping-stone scenes, 10 regions, 12 free steps; scaling
series 4, 8, 12, 20 steps. Per configuration: median time to a proven 1 % and 0.1 % gap (each
its own solve), the fraction proven to 0.1 % within 10 s and 60 s, and, where its size-limited
licence admits the model, Gurobi on the same instance as a time ratio. ``--levers`` measures
each formulation / warm-start / SCIP-setting lever on a sub-suite. Results go to
``bench/results/footsteps.json`` (``footsteps-levers.json``).

``--small`` (issue #6, receding-horizon use): 2, 4 and 6 steps over ``--seeds`` (default 8)
stepping-stone scenes and the receding-horizon cinder-block course, "before" (the rounding
warm start and the earlier SCIP footstep preset) against "after" (the library's defaults),
interleaved per instance; median time to a proven 1 % and 0.1 % gap split into model build,
warm start, SCIP model creation and SCIP optimize, and the time to the first incumbent;
Gurobi where its licence admits the model (``footsteps-small.json``). ``--small --quick``:
2 seeds, 10 s limit, horizon 4 only.

Every set runs twice: "tuned" (seeds 0..K-1, the scenes the SCIP footstep preset and the
levers were measured on, and the Fig. 4-1 course) and "held-out" (as many scenes from a fresh
seed printed at the start and written to the JSON, and cinder-block courses with a random start
and goal; ``--heldout-seed S`` reproduces a run).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from bench.report import (HELDOUT, TUNED, add_heldout_arg, fmt, heldout_rng, heldout_seed, median,
                          print_table, write_json)
from contactmip.footsteps import FormulationOptions, plan_footsteps, random_stepping_stones
from contactmip.footsteps.errors import FootstepSolveError
from contactmip.mip import BackendUnavailable


# The library before issue #6: rounding warm start, SCIP footstep preset with fast separation,
# default heuristics and SCIP's default (reliability pseudo-cost) branching.
BEFORE = {"warm_start": "heuristic",
          "settings": {"separating": "fast", "heuristics": "default", "params": {}}}

LEVERS = {
    "default": {},
    "rounding_warm_start": {"warm_start": "heuristic"},
    "shared_sectors": {"options": FormulationOptions(sectors="shared")},
    "loose_bounds": {"options": FormulationOptions(tight_bounds=False)},
    "no_symmetry": {"options": FormulationOptions(symmetry=False)},
    "original_formulation": {"options": FormulationOptions(tight_bounds=False, symmetry=False),
                             "warm_start": None},
    "scip_block_epigraph": {"settings": {"epigraph": "block"}},
    "scip_heur_off_with_start": {"warm_start": "heuristic",
                                 "settings": {"heuristics_with_incumbent": "off"}},
    "scip_separating_fast": {"settings": {"separating": "fast"}},
    "scip_pscost_branching": {"settings": {"params": {}}},
    "scip_presolve_aggressive": {"settings": {"presolving": "aggressive"}},
    "before_issue6": BEFORE,
}
SMALL_CONFIGS = {"before": BEFORE, "after": {}}


def run_one(problem, gap, time_limit, backend="scip", **kw) -> dict:
    try:
        plan = plan_footsteps(problem, backend, gap=gap, time_limit=time_limit, **kw)
    except BackendUnavailable as err:
        return {"admitted": False, "message": str(err)[:80]}
    except FootstepSolveError as err:
        return {"admitted": True, "solved": False, "time": time_limit, "objective": None,
                "message": str(err)[:80]}
    ok = plan.verify().ok
    return {"admitted": True, "solved": plan.status == "optimal", "time": plan.time,
            "objective": plan.objective, "bound": plan.bound, "verify": ok, "moves": plan.n_moves,
            "warm_start": plan.stats.get("warm_start"),
            "heuristic_objective": plan.stats.get("heuristic_objective"),
            "split": {"build": plan.stats.get("build_time"), "start": plan.stats.get("heuristic_time", 0.0),
                      "scip_model": plan.stats.get("backend_build_time"),
                      "optimize": plan.stats.get("backend_solve_time"),
                      "first_incumbent": plan.stats.get("first_incumbent_time")}}


def measure(problems, time_limit, config: dict, gurobi: bool) -> dict:
    rows = []
    for pb in problems:
        row = {"seed": pb.name}
        for tag, gap in (("1pct", 1e-2), ("0.1pct", 1e-3)):
            row[tag] = run_one(pb, gap, time_limit, **config)
            if gurobi:
                row[f"gurobi_{tag}"] = run_one(pb, gap, time_limit, backend="gurobi", warm_start=None)
        rows.append(row)
        print(f"  {pb.name:>10}: 1% {fmt(row['1pct'].get('time'))} s, 0.1% "
              f"{fmt(row['0.1pct'].get('time'))} s ({'ok' if row['0.1pct'].get('solved') else 'not proven'})",
              flush=True)
    return {"rows": rows, "summary": summarise(rows, time_limit)}


def summarise(rows, time_limit) -> dict:
    def times(tag):
        return [r[tag]["time"] if r[tag].get("solved") else None for r in rows]
    t1, t01 = times("1pct"), times("0.1pct")
    n = len(rows)
    out = {"n": n, "median_1pct": _median_censored(t1, time_limit),
           "median_0.1pct": _median_censored(t01, time_limit),
           "solved_10s": sum(t is not None and t <= 10 for t in t01) / n,
           "solved_60s": sum(t is not None and t <= 60 for t in t01) / n,
           "verified": all(r[k].get("verify", True) for r in rows for k in ("1pct", "0.1pct"))}
    ratios = []
    for r in rows:
        g = r.get("gurobi_1pct", {})
        if g.get("admitted") and g.get("solved") and r["1pct"].get("solved"):
            ratios.append(r["1pct"]["time"] / max(g["time"], 1e-3))
    out["gurobi_admitted"] = sum(r.get("gurobi_1pct", {}).get("admitted", False) for r in rows)
    out["scip_over_gurobi_1pct"] = median(ratios) if ratios else None
    return out


def measure_small(problems, limit, gurobi: bool) -> dict:
    """Before/after (and Gurobi) on the same instances, interleaved so that load drifts hit both."""
    rows = []
    for pb in problems:
        row = {"seed": pb.name}
        for tag, gap in (("1pct", 1e-2), ("0.1pct", 1e-3)):
            for name, cfg in SMALL_CONFIGS.items():
                row[f"{name}_{tag}"] = run_one(pb, gap, limit, **cfg)
            if gurobi:
                row[f"gurobi_{tag}"] = run_one(pb, gap, limit, backend="gurobi", warm_start=None)
        rows.append(row)
    out = {}
    for name in list(SMALL_CONFIGS) + (["gurobi"] if gurobi else []):
        for tag in ("1pct", "0.1pct"):
            rs = [r[f"{name}_{tag}"] for r in rows if r[f"{name}_{tag}"].get("admitted")]
            if not rs:
                out[f"{name}_{tag}"] = {"admitted": 0}
                continue
            t = [r["time"] if r.get("solved") else None for r in rs]
            d = {"admitted": len(rs), "median": _median_censored(t, limit),
                 "max": max(limit if v is None else v for v in t),
                 "verified": all(r.get("verify", False) for r in rs)}
            if name != "gurobi":
                for k in ("build", "start", "scip_model", "optimize", "first_incumbent"):
                    vals = [r["split"][k] for r in rs if r["split"].get(k) is not None]
                    d[k] = float(np.median(vals)) if vals else None
            out[f"{name}_{tag}"] = d
        if name != "gurobi" and gurobi:
            for tag in ("1pct", "0.1pct"):
                ratios = [r[f"{name}_{tag}"]["time"] / max(r[f"gurobi_{tag}"]["time"], 1e-3) for r in rows
                          if r[f"gurobi_{tag}"].get("solved") and r[f"{name}_{tag}"].get("solved")]
                out[f"{name}_{tag}"]["over_gurobi"] = median(ratios) if ratios else None
    # same optimum: each configuration's plan within the requested gap of every proven bound
    worst = 0.0
    for r in rows:
        for tag, gap in (("1pct", 1e-2), ("0.1pct", 1e-3)):
            rs = [r[k] for k in r if k.endswith("_" + tag) and isinstance(r[k], dict) and r[k].get("solved")]
            if rs:
                lb = max(x["bound"] for x in rs)
                worst = max(worst, max(x["objective"] / lb - 1 - gap / (1 - gap) for x in rs) if lb > 0 else 0.0)
    return {"rows": rows, "summary": out, "consistent": worst <= 1e-6, "worst_excess": worst}


def measure_receding(courses, horizon, limit) -> dict:
    """Per-replan solve times of receding-horizon walks over ``courses``, before and after
    (times pooled over the courses)."""
    from contactmip.footsteps.receding import receding_horizon
    out = {}
    for name, cfg in SMALL_CONFIGS.items():
        kw = {"settings": cfg.get("settings"), "start": cfg.get("warm_start", "auto")}
        for tag, gap in (("1pct", 1e-2), ("0.1pct", 1e-3)):
            walks = [receding_horizon(pb, horizon=horizon, execute=2, gap=gap, time_limit=limit,
                                      **kw) for pb in courses]
            t = np.concatenate([r.times for r in walks])
            out[f"{name}_{tag}"] = {"replans": int(t.size), "median": float(np.median(t)),
                                    "max": float(t.max()),
                                    "verified": all(r.verify().ok for r in walks),
                                    "all_optimal": all(s["status"] == "optimal"
                                                       for r in walks for s in r.solves),
                                    "starts": [s["warm_start"] for r in walks for s in r.solves]}
    return out


def heldout_courses(held: int, k: int):
    """``k`` cinder-block courses of the Fig. 4-1 terrain with a random start (x ~ U[0.2, 0.5])
    and goal (x ~ U[2.9, 3.2], y ~ U[-0.3, 0.3], yaw ~ U[-0.5, 0.5]), from the held-out seed."""
    from contactmip.footsteps.scenes import START_LEFT, START_RIGHT
    from contactmip.footsteps.terrain_scenes import cinderblocks
    base, rng = cinderblocks(), heldout_rng(held, 4)
    out = []
    for i in range(k):
        shift = np.array([rng.uniform(0.2, 0.5), 0.0, 0.0, 0.0])
        goal = np.array([rng.uniform(2.9, 3.2), rng.uniform(-0.3, 0.3), 0.0, rng.uniform(-0.5, 0.5)])
        out.append(base.with_(start_right=START_RIGHT + shift, start_left=START_LEFT + shift,
                              goal=goal, name=f"cinderblocks-h{i}"))
    return out


def stones(n_steps: int, seeds: int, held: int | None = None) -> list:
    """``seeds`` Fig. 2-2 scenes of ``n_steps`` free steps: tuned (``default_rng(s)``, s < seeds)
    or, given the held-out seed, one held-out stream per size."""
    def rng(s):
        return np.random.default_rng(s) if held is None else heldout_rng(held, n_steps, s)
    tag = "s" if held is None else "h"
    return [random_stepping_stones(rng(s), n_steps=n_steps).with_(name=f"{tag}{s}-n{n_steps}")
            for s in range(seeds)]


def small(args, limit, held) -> dict:
    from contactmip.footsteps.terrain_scenes import cinderblocks
    from contactmip.mip.solve import backend_available
    seeds = args.seeds or (2 if args.quick else 8)
    gurobi = backend_available("gurobi")
    res = {"seeds": seeds, "time_limit": limit, "heldout_seed": held,
           "load_before": os.getloadavg(), "steps": {}, "receding": {}}
    table = []
    for n in (2, 4, 6):
        for part, h in ((TUNED, None), (HELDOUT, held)):
            print(f"small: {n} steps, {seeds} {part} seeds", flush=True)
            res["steps"].setdefault(n, {})[part] = m = measure_small(stones(n, seeds, h), limit,
                                                                      gurobi)
            for key, d in m["summary"].items():
                table.append({"set": f"steps-{n}", "part": part, "config": key, **d})
    courses = {TUNED: [cinderblocks()], HELDOUT: heldout_courses(held, 1 if args.quick else 3)}
    for h in ((4,) if args.quick else (4, 6)):
        for part, cs in courses.items():
            print(f"small: receding horizon {h}, {len(cs)} {part} cinder-block course(s)",
                  flush=True)
            res["receding"].setdefault(h, {})[part] = rh = measure_receding(cs, h, limit)
            for key, d in rh.items():
                table.append({"set": f"receding-{h}", "part": part, "config": key,
                              "admitted": d["replans"],
                              **{k: d[k] for k in ("median", "max", "verified")}})
    res["load_after"] = os.getloadavg()
    print_table(table, ["set", "part", "config", "admitted", "median", "max", "build", "start",
                        "scip_model", "optimize", "first_incumbent", "over_gurobi", "verified"],
                f"small plans, median s to the proven gap ({seeds} seeds per part; tuned: seeds "
                f"0..{seeds - 1} and the Fig. 4-1 course; held-out: seed {held}; load "
                f"{res['load_before'][0]:.2f} -> {res['load_after'][0]:.2f})")
    bad = [(n, part) for n, parts in res["steps"].items() for part, m in parts.items()
           if not m["consistent"]]
    print("same optimum within the gap in every configuration:", "yes" if not bad else f"NO at {bad}")
    return res


def _median_censored(times, limit):
    """Median with unsolved instances counted at the time limit (a lower bound on the truth)."""
    vals = [limit if t is None else t for t in times]
    return float(np.median(vals)) if vals else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.footsteps", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="about two minutes: fewer seeds, 10 s limit")
    ap.add_argument("--levers", action="store_true", help="measure each lever on a sub-suite")
    ap.add_argument("--small", action="store_true",
                    help="2-6-step plans and the receding-horizon course, before vs after (issue #6)")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--time-limit", type=float, default=None)
    add_heldout_arg(ap)
    args = ap.parse_args(argv)
    held = heldout_seed(args.heldout_seed)
    seeds = args.seeds or (3 if args.quick else 20)
    limit = args.time_limit or (10.0 if args.quick else 60.0)
    scaling = (4, 8) if args.quick else (4, 8, 12, 20)
    results = {"time_limit": limit, "seeds": seeds, "heldout_seed": held}
    t0 = time.perf_counter()
    parts = ((TUNED, None), (HELDOUT, held))

    if args.small:
        results = {**small(args, args.time_limit or (10.0 if args.quick else 30.0), held),
                   "wall_time": time.perf_counter() - t0}
        path = write_json("footsteps-small", results)
        print(f"wrote {path} ({results['wall_time']:.0f} s)")
        return 0
    if args.levers:
        results["levers"] = {}
        for name, cfg in LEVERS.items():
            print(f"lever {name}", flush=True)
            results["levers"][name] = {part: measure(stones(8, seeds, h), limit, cfg, gurobi=False)
                                       for part, h in parts}
        rows = [{"lever": k, "set": part, **v[part]["summary"]}
                for k, v in results["levers"].items() for part, _ in parts]
        print_table(rows, ["lever", "set", "n", "median_1pct", "median_0.1pct", "solved_10s",
                           "verified"],
                    f"levers: {seeds} seeds x 8 steps per set, time limit {limit:g} s "
                    f"(held-out: seed {held})")
    else:
        results["suite"], results["scaling"] = {}, {}
        for part, h in parts:
            print(f"Fig. 2-2 suite: {seeds} {part} seeds, 12 steps, 10 regions", flush=True)
            results["suite"][part] = measure(stones(12, seeds, h), limit, {}, gurobi=True)
        for n in scaling:
            for part, h in parts:
                print(f"scaling: {n} steps, {part}", flush=True)
                results["scaling"].setdefault(n, {})[part] = measure(
                    stones(n, max(3, seeds // 4), h), limit, {}, gurobi=True)
        rows = [{"set": "suite-12", "part": part, **results["suite"][part]["summary"]}
                for part, _ in parts] + \
               [{"set": f"steps-{n}", "part": part, **v[part]["summary"]}
                for n, v in results["scaling"].items() for part, _ in parts]
        print_table(rows, ["set", "part", "n", "median_1pct", "median_0.1pct", "solved_10s",
                           "solved_60s", "gurobi_admitted", "scip_over_gurobi_1pct", "verified"],
                    f"SCIP default (time limit {limit:g} s; tuned: seeds 0..{seeds - 1}, "
                    f"held-out: seed {held})")
    results["wall_time"] = time.perf_counter() - t0
    path = write_json("footsteps-levers" if args.levers else "footsteps", results)
    print(f"wrote {path} ({results['wall_time']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
