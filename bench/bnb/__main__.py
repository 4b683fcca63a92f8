"""bnb vs SCIP (contact preset) vs Gurobi (where its licence admits the model) on the same
cart-pole hybrid MPC instances in the same run; the one-step controller MIQP's p50/p99.

Prints a table and writes bench/results/bnb.json. ``--quick``: fewer instances, a 15 s cap.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from contactmip.mip import BackendUnavailable, backend_available, solve

from .instances import cartpole_mpc, cartpole_states

GAP = 0.01
SOLVERS = ("bnb", "scip", "gurobi")


def run_one(std, backend, cap):
    """Time to a proven 1 % gap (inf if not within cap) and the gap after 3 s."""
    try:
        r = solve(std, backend, gap=GAP, time_limit=cap)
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
        from contactmip.mip.result import relative_gap
        out["gap3"] = relative_gap(o, b)
    else:
        out["gap3"] = solve(std, backend, gap=GAP, time_limit=3.0).gap
    if backend == "bnb":
        s = r.settings["stats"]
        out.update(nodes_per_s=s["nodes_per_s"], node_qp_time=s["node_qp_time"],
                   bookkeeping_time=s["bookkeeping_time"], daqp_solves=s.get("daqp", 0),
                   farkas=s.get("farkas", 0), strong=s["strong_solves"])
    return out


def one_step(count, seed=5):
    """Solve times (s) of the horizon-1 MIQP: through solve() on a compiled model, and through a
    Session that keeps the solver between ticks (the controller's use)."""
    from contactmip.mip.bnb import Session

    m, v = cartpole_mpc(None, 1)
    base = m.compile()
    session = Session(base)
    idx = v["x"][0].idx.reshape(-1)
    cold, warm = [], []
    for x0 in cartpole_states(count, seed=seed):
        std = cartpole_mpc(x0, 1)[0].compile()
        t0 = time.perf_counter()
        solve(std, "bnb", gap=1e-4)
        cold.append(time.perf_counter() - t0)
        lb, ub = base.lb.copy(), base.ub.copy()
        lb[idx] = ub[idx] = x0
        t0 = time.perf_counter()
        session.solve(lb, ub, gap=1e-4)
        warm.append(time.perf_counter() - t0)
    return np.array(cold), np.array(warm)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench.bnb")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--instances", type=int, default=None)
    args = ap.parse_args(argv)
    count = args.instances or (8 if args.quick else 20)
    cap = 15.0 if args.quick else 60.0
    rows = []
    for i, x0 in enumerate(cartpole_states(count, seed=1)):
        std = cartpole_mpc(x0, 20)[0].compile()
        row = {"instance": i, "x0": x0.tolist()}
        for b in SOLVERS:
            if backend_available(b):
                row[b] = run_one(std, b, cap)
        rows.append(row)
        print(i, {b: (round(row[b].get("t_gap", np.nan), 3) if b in row else None) for b in SOLVERS},
              flush=True)
    feasible = [r for r in rows if r["bnb"].get("status") != "infeasible"]
    summary = {}
    for b in SOLVERS:
        res = [r[b] for r in feasible if b in r and "t_gap" in r[b]]
        if not res:
            continue
        t = np.array([x["t_gap"] for x in res])
        summary[b] = {"instances": len(res), "median_t_gap": float(np.median(t)),
                      "within_3s": float(np.mean(t <= 3.0)),
                      "median_gap_3s": float(np.median([x["gap3"] for x in res]))}
    paired = [r for r in feasible if "t_gap" in r.get("gurobi", {})]
    if paired:
        ratio = [r["bnb"]["t_gap"] / r["gurobi"]["t_gap"] for r in paired]
        summary["bnb_over_gurobi_median_ratio"] = float(np.median(ratio))
    ratio_s = [r["bnb"]["t_gap"] / r["scip"]["t_gap"] for r in feasible if "t_gap" in r.get("scip", {})]
    if ratio_s:
        summary["bnb_over_scip_median_ratio"] = float(np.median(ratio_s))
    bnb = [r["bnb"] for r in feasible]
    tot_qp = sum(x["node_qp_time"] for x in bnb)
    tot_bk = sum(x["bookkeeping_time"] for x in bnb)
    summary["bnb_time_split"] = {"node_qp": tot_qp / max(tot_qp + tot_bk, 1e-12),
                                 "bookkeeping": tot_bk / max(tot_qp + tot_bk, 1e-12)}
    summary["bnb_nodes_per_s_median"] = float(np.median([x["nodes_per_s"] for x in bnb]))
    t1, s1 = one_step(50 if args.quick else 300)
    summary["one_step"] = {"p50_ms": 1e3 * float(np.percentile(t1, 50)),
                           "p99_ms": 1e3 * float(np.percentile(t1, 99)),
                           "session_p50_ms": 1e3 * float(np.percentile(s1, 50)),
                           "session_p99_ms": 1e3 * float(np.percentile(s1, 99))}
    print(f"\n{'solver':8s} {'n':>3s} {'median t(1%)':>13s} {'<=3s':>6s} {'gap@3s':>8s}")
    for b in SOLVERS:
        if b in summary:
            s = summary[b]
            print(f"{b:8s} {s['instances']:3d} {s['median_t_gap']:13.3f} {s['within_3s']:6.0%} "
                  f"{s['median_gap_3s']:8.2%}")
    print(json.dumps({k: v for k, v in summary.items() if k not in SOLVERS}, indent=1))
    out = Path(__file__).resolve().parents[1] / "results" / "bnb.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"quick": args.quick, "cap": cap, "summary": summary, "rows": rows},
                              indent=1, default=float))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
