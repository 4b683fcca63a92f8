"""bnb vs SCIP (contact preset) vs Gurobi (where its licence admits the model) on the same
cart-pole hybrid MPC instances in the same run, and the one-step (horizon-1) controller MIQP.

Instances: ``bench.mip.instances.cartpole_frictionless_instance`` (horizon 20, 184 columns,
40 binaries; Gurobi's pip licence admits it), x0 = (0, 0, xdot ~ U[-8, 8], thetadot ~ U[-pi, pi]),
each solver given the instance's rollout warm start. ``--friction`` adds the 160-binary
friction class (bnb and SCIP only). Prints a table and writes bench/results/bnb.json.
``--quick``: 6 instances, 60 one-step ticks, a 15 s cap.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from contactmip.mip import BackendUnavailable, backend_available, solve
from contactmip.mip.result import relative_gap

from .instances import cartpole_frictionless_instance, cartpole_instance, draw_state, one_step

GAP = 0.01
SOLVERS = ("bnb", "scip", "gurobi")
QP_KEYS = ("daqp_time", "farkas_time", "highs_qp_time")


def run_one(std, backend, cap, warm_start):
    """Time to a proven 1 % gap (inf if not within cap) and the gap reached by 3 s."""
    try:
        r = solve(std, backend, gap=GAP, time_limit=cap, warm_start=warm_start)
    except BackendUnavailable as err:
        return {"skipped": str(err)}
    out = {"status": r.status, "time": r.time, "nodes": r.nodes, "objective": r.objective,
           "bound": r.bound}
    out["t_gap"] = r.time if r.status in ("optimal", "infeasible") else np.inf
    if out["t_gap"] <= 3.0:
        out["gap3"] = min(r.gap, GAP) if r.status == "optimal" else 0.0
    elif backend == "bnb":  # read the anytime trace at 3 s
        before = [(b, o) for t, b, o in r.trace if t <= 3.0]
        b, o = before[-1] if before else (-np.inf, np.inf)
        out["gap3"] = relative_gap(o, b)
    else:
        out["gap3"] = solve(std, backend, gap=GAP, time_limit=3.0, warm_start=warm_start).gap
    if backend == "bnb":
        out["stats"] = r.settings["stats"]
    return out


def suite(make, count, cap, seed, solvers):
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(count):
        inst = make(rng)
        std = inst.model.compile()
        row = {"instance": i, **inst.meta}
        for b in solvers:
            if backend_available(b):
                row[b] = run_one(std, b, cap, inst.warm_start)
        rows.append(row)
        print(i, {b: (round(row[b].get("t_gap", np.nan), 3) if b in row else None) for b in solvers},
              flush=True)
    return rows


def summarise(rows, solvers):
    feasible = [r for r in rows if r["bnb"].get("status") != "infeasible"]
    summary = {}
    for b in solvers:
        res = [r[b] for r in feasible if b in r and "t_gap" in r[b]]
        if not res:
            continue
        t = np.array([x["t_gap"] for x in res])
        summary[b] = {"instances": len(res), "median_t_gap": float(np.median(t)),
                      "within_3s": float(np.mean(t <= 3.0)),
                      "median_gap_3s": float(np.median([x["gap3"] for x in res])),
                      "median_nodes": float(np.median([x["nodes"] for x in res]))}
    for ref in ("gurobi", "scip"):
        paired = [r for r in feasible if "t_gap" in r.get(ref, {}) and "t_gap" in r["bnb"]]
        if paired:
            ratio = [r["bnb"]["t_gap"] / r[ref]["t_gap"] for r in paired]
            summary[f"bnb_over_{ref}_median_ratio"] = float(np.median(ratio))
            summary[f"median_t_gap_{ref}_paired"] = float(np.median([r[ref]["t_gap"] for r in paired]))
    stats = [r["bnb"]["stats"] for r in feasible if "stats" in r["bnb"]]
    if stats:
        tot = {k: sum(s.get(k, 0.0) for s in stats) for k in stats[0]}
        total = max(tot["total_time"], 1e-12)
        summary["bnb_time_split"] = {
            "daqp": tot["daqp_time"] / total, "highs_farkas": tot["farkas_time"] / total,
            "highs_qp": tot["highs_qp_time"] / total, "propagation": tot["propagate_time"] / total,
            "bookkeeping": 1.0 - sum(tot[k] for k in QP_KEYS) / total - tot["propagate_time"] / total}
        summary["bnb_nodes_per_s_median"] = float(np.median([s["nodes_per_s"] for s in stats]))
        summary["bnb_per_qp_solve_ms"] = 1e3 * tot["daqp_time"] / max(tot["daqp"], 1)
        summary["bnb_daqp_iterations_per_solve"] = tot["daqp_iterations"] / max(tot["daqp"], 1)
        summary["bnb_strong_share_of_solves"] = tot["strong_solves"] / max(tot["daqp"], 1)
        summary["bnb_highs_calls_per_node"] = (tot["farkas"] + tot["highs_qp"]) / max(
            sum(r["bnb"]["nodes"] for r in feasible), 1)
    return summary


def one_step_ticks(count, frictionless, seed=5):
    """Solve times (s) of the horizon-1 controller MIQP per back-end, on compiled models (the
    model build is the controller's, timed apart)."""
    rng = np.random.default_rng(seed)
    times = {b: [] for b in SOLVERS if backend_available(b)}
    build, status = [], []
    for _ in range(count):
        t0 = time.perf_counter()
        std = one_step(draw_state(rng), frictionless).model.compile()
        build.append(time.perf_counter() - t0)
        for b in list(times):
            t0 = time.perf_counter()
            try:
                r = solve(std, b, gap=1e-4)
            except BackendUnavailable:
                del times[b]
                continue
            times[b].append(time.perf_counter() - t0)
            if b == "bnb":
                status.append(r.status)
    out = {"build_p50_ms": 1e3 * float(np.median(build)),
           "bnb_statuses": {s: status.count(s) for s in set(status)}}
    for b, t in times.items():
        out[b] = {"p50_ms": 1e3 * float(np.percentile(t, 50)), "p99_ms": 1e3 * float(np.percentile(t, 99))}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench.bnb")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--instances", type=int, default=None)
    ap.add_argument("--friction", action="store_true", help="also the 160-binary friction class")
    ap.add_argument("--ticks", type=int, default=None, help="one-step controller solves")
    args = ap.parse_args(argv)
    count = args.instances or (6 if args.quick else 20)
    cap = 15.0 if args.quick else 60.0
    ticks = args.ticks or (60 if args.quick else 300)
    env = {"cpus": os.cpu_count(), "loadavg_start": os.getloadavg(),
           "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")}
    results = {"quick": args.quick, "cap": cap, "env": env}
    rows = suite(cartpole_frictionless_instance, count, cap, 1, SOLVERS)
    results["frictionless"] = {"summary": summarise(rows, SOLVERS), "rows": rows}
    if args.friction:
        rows_f = suite(cartpole_instance, count, cap, 2, ("bnb", "scip"))
        results["friction"] = {"summary": summarise(rows_f, ("bnb", "scip")), "rows": rows_f}
    results["one_step"] = {"frictionless": one_step_ticks(ticks, True),
                           "friction": one_step_ticks(ticks, False)}
    env["loadavg_end"] = os.getloadavg()
    for cls in ("frictionless", "friction"):
        if cls not in results:
            continue
        summary = results[cls]["summary"]
        print(f"\ncart-pole {cls}, horizon 20, gap {GAP:.0%}")
        print(f"{'solver':8s} {'n':>3s} {'median t(1%)':>13s} {'<=3s':>6s} {'gap@3s':>8s} {'nodes':>7s}")
        for b in SOLVERS:
            if b in summary:
                s = summary[b]
                print(f"{b:8s} {s['instances']:3d} {s['median_t_gap']:13.3f} {s['within_3s']:6.0%} "
                      f"{s['median_gap_3s']:8.2%} {s['median_nodes']:7.0f}")
        print(json.dumps({k: v for k, v in summary.items() if k not in SOLVERS}, indent=1))
    print("\none-step controller MIQP (horizon 1):")
    print(json.dumps(results["one_step"], indent=1))
    out = Path(__file__).resolve().parents[1] / "results" / "bnb.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=1, default=float))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
