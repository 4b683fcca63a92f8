"""Footstep MIQCQP benchmark: ``python -m bench.footsteps [--quick] [--levers]``.

Suite (Fig. 2-2): 20 seeded random stepping-stone scenes, 10 regions, 12 free steps; scaling
series 4, 8, 12, 20 steps. Per configuration: median time to a proven 1 % and 0.1 % gap (each
its own solve), the fraction proven to 0.1 % within 10 s and 60 s, and, where its size-limited
licence admits the model, Gurobi on the same instance as a time ratio. ``--levers`` measures
each formulation / warm-start / SCIP-setting lever on a sub-suite. Results go to
``bench/results/footsteps.json`` (``footsteps-levers.json``).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from bench.report import fmt, median, print_table, write_json
from contactmip.footsteps import FormulationOptions, plan_footsteps, random_stepping_stones
from contactmip.footsteps.errors import FootstepSolveError
from contactmip.mip import BackendUnavailable


LEVERS = {
    "default": {},
    "no_warm_start": {"warm_start": None},
    "shared_sectors": {"options": FormulationOptions(sectors="shared")},
    "loose_bounds": {"options": FormulationOptions(tight_bounds=False)},
    "no_symmetry": {"options": FormulationOptions(symmetry=False)},
    "original_formulation": {"options": FormulationOptions(tight_bounds=False, symmetry=False),
                             "warm_start": None},
    "scip_block_epigraph": {"settings": {"epigraph": "block"}},
    "scip_heur_off_with_start": {"settings": {"heuristics_with_incumbent": "off"}},
    "scip_separating_fast": {"settings": {"separating": "fast"}},
    "scip_presolve_aggressive": {"settings": {"presolving": "aggressive"}},
}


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
            "warm_start": plan.info.get("warm_start"),
            "heuristic_objective": plan.info.get("heuristic_objective")}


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


def _median_censored(times, limit):
    """Median with unsolved instances counted at the time limit (a lower bound on the truth)."""
    vals = [limit if t is None else t for t in times]
    return float(np.median(vals)) if vals else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.footsteps", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="about two minutes: fewer seeds, 10 s limit")
    ap.add_argument("--levers", action="store_true", help="measure each lever on a sub-suite")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--time-limit", type=float, default=None)
    args = ap.parse_args(argv)
    seeds = args.seeds or (3 if args.quick else 20)
    limit = args.time_limit or (10.0 if args.quick else 60.0)
    scaling = (4, 8) if args.quick else (4, 8, 12, 20)
    results = {"time_limit": limit, "seeds": seeds}
    t0 = time.perf_counter()

    def suite(n_steps, n):
        return [random_stepping_stones(np.random.default_rng(s), n_steps=n_steps).with_(name=f"s{s}-n{n_steps}")
                for s in range(n)]

    if args.levers:
        results["levers"] = {}
        for name, cfg in LEVERS.items():
            print(f"lever {name}", flush=True)
            results["levers"][name] = measure(suite(8, seeds), limit, cfg, gurobi=False)
        rows = [{"lever": k, **v["summary"]} for k, v in results["levers"].items()]
        print_table(rows, ["lever", "n", "median_1pct", "median_0.1pct", "solved_10s", "verified"],
                    f"levers: {seeds} seeds x 8 steps, time limit {limit:g} s")
    else:
        print(f"Fig. 2-2 suite: {seeds} seeds, 12 steps, 10 regions", flush=True)
        results["suite"] = measure(suite(12, seeds), limit, {}, gurobi=True)
        results["scaling"] = {}
        for n in scaling:
            print(f"scaling: {n} steps", flush=True)
            results["scaling"][n] = measure(suite(n, max(3, seeds // 4)), limit, {}, gurobi=True)
        rows = [{"set": "suite-12", **results["suite"]["summary"]}] + \
               [{"set": f"steps-{n}", **v["summary"]} for n, v in results["scaling"].items()]
        print_table(rows, ["set", "n", "median_1pct", "median_0.1pct", "solved_10s", "solved_60s",
                           "gurobi_admitted", "scip_over_gurobi_1pct", "verified"],
                    f"SCIP default (time limit {limit:g} s)")
    results["wall_time"] = time.perf_counter() - t0
    path = write_json("footsteps-levers" if args.levers else "footsteps", results)
    print(f"wrote {path} ({results['wall_time']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
