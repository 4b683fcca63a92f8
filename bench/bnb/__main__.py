"""bnb vs SCIP (contact preset) vs Gurobi (where its licence admits the model) on the same
cart-pole hybrid MPC instances in the same run, and the one-step (horizon-1) controller MIQP.

Instances: ``bench.mip.instances.cartpole_frictionless_instance`` (horizon 20, 184 columns,
40 binaries; Gurobi's pip licence admits it), x0 = (0, 0, xdot ~ U[-8, 8], thetadot ~ U[-pi, pi]),
each solver given the instance's rollout warm start. ``--friction`` adds the 160-binary
friction class (bnb and SCIP only). Prints a table and writes bench/results/bnb.json.
``--quick``: 6 instances, 60 one-step ticks, a 15 s cap.

``--humanoid`` runs only the humanoid MIQPs of issue #3 (``instances.humanoid_instance``, 380
binaries; 10 instances, 4 with ``--quick``): the gap of bnb and SCIP after 3 s, against the thesis'
Fig. 5-5 (Gurobi), written to bench/results/bnb-humanoid.json.

Every part runs on two sets side by side: "tuned" (the fixed seeds bnb's ``Settings`` were
measured on) and "held-out" (as many instances, or ticks, drawn from a fresh seed printed at
the start and written to the JSON; ``--heldout-seed S`` reproduces a run).

``--workload [--quick] [--seed S]`` runs only the suite on the workload's own distribution
(``bench.bnb.workload``: states from LQR / net rollouts after pushes of the evaluation grids, for
the cart-pole with and without friction and the humanoid), written to
bench/results/bnb-workload.json.
"""
from __future__ import annotations

import argparse
import json
import os
import secrets
import time
from pathlib import Path

import numpy as np

from contactmip.mip import BackendUnavailable, backend_available, solve
from contactmip.outcome import relative_gap

from bench.report import (HELDOUT, TUNED, add_heldout_arg, heldout_rng, heldout_seed,
                          print_table, write_json)

from .inplace import INPLACE, changed as changed_entries
from .workload import (COUNTS as WORKLOAD_SUITES, heuristics, print_heuristics, print_workload,
                       workload)
from .instances import (cartpole_frictionless_instance, cartpole_instance, draw_state,
                        humanoid_instance, one_step)

GAP = 0.01
SOLVERS = ("bnb", "scip", "gurobi")
QP_KEYS = ("qp_time", "farkas_time", "highs_qp_time", "clarabel_qp_time")
# the original's humanoid MIQP (LearningMPC.jl, boxatlas.jl: 38 binaries per step, N = 10)
HUMANOID_SIZE = {"rows": 2060, "columns": 981, "binaries": 380}
# Fig. 5-5 (thesis text lines 3721-3733): Gurobi, 3 s, ~33,700 samples; a histogram of gaps in
# [0, 1] and "an additional 932 samples" with gaps 1.1 .. 106 (10^6, superscript lost?) off the
# plot, "less than 3%".
THESIS_FIG_5_5 = {"samples": 33700, "gap_above_1": 932, "share_gap_above_1": 932 / 33700}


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
        out["stats"] = r.stats
    return out


def suite(make, count, cap, seed, heldout, stream, solvers):
    """``count`` tuned instances (``default_rng(seed)``) and ``count`` held-out ones, interleaved
    (a slow spell of the machine hits both); rows per set."""
    rngs = {TUNED: np.random.default_rng(seed), HELDOUT: heldout_rng(heldout, stream)}
    # one untimed solve per back-end first, on an instance of another seed: what a process does
    # once (loading compiled kernels, Gurobi's licence, SCIP's plug-ins) stays out of the table
    warm = make(np.random.default_rng(seed + 1000))
    for b in solvers:
        if backend_available(b):
            solve(warm.model.compile(), b, gap=GAP, time_limit=5.0, warm_start=warm.warm_start)
    rows = {part: [] for part in rngs}
    for i in range(count):
        for part, rng in rngs.items():
            inst = make(rng)
            std = inst.model.compile()
            row = {"instance": i, **inst.meta}
            for b in solvers:
                if backend_available(b):
                    row[b] = run_one(std, b, cap, inst.warm_start)
            rows[part].append(row)
            print(part, i, {b: (round(row[b].get("t_gap", np.nan), 3) if b in row else None)
                            for b in solvers}, flush=True)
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
        tot = {k: sum(s.get(k, 0.0) for s in stats) for k, v in stats[0].items()
               if isinstance(v, (int, float))}      # "end" (why the search stopped) is a word
        total = max(tot["total_time"], 1e-12)
        summary["bnb_time_split"] = {
            "node_qp_engine": tot["qp_time"] / total, "highs_farkas": tot["farkas_time"] / total,
            "highs_qp": tot["highs_qp_time"] / total,
            "clarabel_qp": tot["clarabel_qp_time"] / total, "propagation": tot["propagate_time"] / total,
            "bookkeeping": 1.0 - sum(tot[k] for k in QP_KEYS) / total - tot["propagate_time"] / total}
        summary["bnb_nodes_per_s_median"] = float(np.median([s["nodes_per_s"] for s in stats]))
        summary["bnb_per_qp_solve_ms"] = 1e3 * tot["qp_time"] / max(tot["qp"], 1)
        summary["bnb_qp_iterations_per_solve"] = tot["qp_iterations"] / max(tot["qp"], 1)
        summary["bnb_strong_share_of_solves"] = tot["strong_solves"] / max(tot["qp"], 1)
        summary["bnb_highs_calls_per_node"] = (tot["farkas"] + tot["highs_qp"]) / max(
            sum(r["bnb"]["nodes"] for r in feasible), 1)
    return summary


def one_step_ticks(states, frictionless):
    """Solve times (s) of the horizon-1 controller MIQP per back-end over ``states``. Each
    back-end runs its own pass over the same states, as a controller would: build the tick's
    model (timed apart), solve it (timed), next tick -- so no other solver's work sits between
    two of its ticks. ``bnb``, ``scip``, ``gurobi``: a fresh solve per tick; ``bnb_session``:
    one ``Session`` following the ticks; ``scip_inplace``, ``gurobi_inplace``: one SCIP /
    Gurobi model updated in place (``bench.bnb.inplace``), each with the previous answer as
    warm start, as the Session has. Every answer is compared with the fresh bnb solve."""
    from contactmip.mip.bnb import Session

    count = len(states)
    # the Session, the controller's path, runs one pass after each other solver's, so a slow
    # spell of the machine (it drifts by up to 2x for minutes) decides one pass, not the
    # figure: its p50 / p99 are the medians over the passes, each pass listed
    solvers = [b for b in SOLVERS if backend_available(b)]
    solvers += [f"{b}_inplace" for b in INPLACE if backend_available(b)]
    passes = [p for b in solvers for p in (b, "bnb_session")]
    times, build, reference, status, session_times, rebuilds = {}, [], [], [], [], {}
    changes, previous = [], None
    for b in passes:
        session, inplace, t = None, None, []
        for i, x0 in enumerate(states):
            t0 = time.perf_counter()
            std = one_step(x0, frictionless).model.compile()
            if b == passes[0]:
                build.append(time.perf_counter() - t0)
                if previous is not None:
                    cols, rows, entries = changed_entries(previous, std)
                    changes.append((cols.size, rows.size, len(entries)))
                previous = std
            t0 = time.perf_counter()
            try:
                if b == "bnb_session":
                    session = session or Session(std)
                    r = session.solve(std=std, gap=1e-4)
                elif b.endswith("_inplace"):
                    inplace = inplace or INPLACE[b.removesuffix("_inplace")]()
                    r = inplace.solve(std, gap=1e-4)
                else:
                    r = solve(std, b, gap=1e-4)
            except BackendUnavailable:
                break
            t.append(time.perf_counter() - t0)
            if b == "bnb":
                reference.append(r)
                status.append(r.status)
            elif reference:
                ref = reference[i]
                if r.status != ref.status or abs(r.objective - ref.objective) > 1e-3 * (1 + abs(ref.objective)):
                    status.append(f"{b} disagrees ({r.status} {r.objective:.6g})")
        if inplace is not None:
            rebuilds[b] = inplace.rebuilds
            inplace.close()
        if len(t) == count:
            if b == "bnb_session":
                session_times.append(t)
            else:
                times[b] = t
    out = {"ticks": count, "build_p50_ms": 1e3 * float(np.median(build)),
           "bnb_statuses": {s: status.count(s) for s in set(status)},
           "inplace_rebuilds": rebuilds,
           "changes_per_tick_median": dict(zip(("bounds", "sides", "coefficients"),
                                               np.median(changes, axis=0).tolist()))}
    for b, t in times.items():
        out[b] = {"p50_ms": 1e3 * float(np.percentile(t, 50)), "p99_ms": 1e3 * float(np.percentile(t, 99))}
    if session_times:
        each = [{"p50_ms": 1e3 * float(np.percentile(t, 50)), "p99_ms": 1e3 * float(np.percentile(t, 99))}
                for t in session_times]
        out["bnb_session"] = {k: float(np.median([e[k] for e in each])) for k in ("p50_ms", "p99_ms")}
        out["bnb_session_passes"] = each
    return out


def gap_by(r, t):
    """Relative gap of the anytime trace at solver time ``t`` (inf before both bounds exist)."""
    before = [(b, o) for tt, b, o in r.trace if tt <= t]
    if r.time <= t:
        before.append((r.bound, r.objective))
    b, o = before[-1] if before else (-np.inf, np.inf)
    return relative_gap(o, b)


def humanoid(count, heldout, seed=3, limit=3.0):
    """bnb and SCIP on ``count`` tuned and ``count`` held-out humanoid MIQPs, interleaved,
    with a ``limit`` s time limit."""
    rngs = {TUNED: np.random.default_rng(seed), HELDOUT: heldout_rng(heldout, 3)}
    rows, size = {part: [] for part in rngs}, None
    for i in range(count):
        for part, rng in rngs.items():
            inst = humanoid_instance(rng)
            std = inst.model.compile()
            size = {"rows": std.m, "columns": std.n, "binaries": int(std.integer.sum()),
                    "fixed_columns": int((std.lb == std.ub).sum())}
            row = {"instance": i, **inst.meta}
            for b in ("bnb", "scip"):
                try:
                    r = solve(std, b, gap=GAP, time_limit=limit, warm_start=inst.warm_start)
                except BackendUnavailable as err:
                    row[b] = {"skipped": str(err)}
                    continue
                row[b] = {"status": r.status, "gap": r.gap, "gap_trace_3s": gap_by(r, limit),
                          "bound": r.bound, "objective": r.objective, "nodes": r.nodes,
                          "time": r.time, "warm_start": r.warm_start,
                          "check_ok": r.check(tol=1e-4).ok, "message": r.message}
                if b == "bnb":
                    row[b]["stats"] = r.stats
            rows[part].append(row)
            print(part, i, {b: (row[b].get("status"), round(row[b].get("gap", np.nan), 4),
                                round(row[b].get("time", np.nan), 2)) for b in ("bnb", "scip")},
                  flush=True)
    return {"limit": limit, "seed": seed, "heldout_seed": heldout, "size": size,
            "reference_size": HUMANOID_SIZE, "thesis_fig_5_5": THESIS_FIG_5_5,
            "summary": {part: humanoid_summary(r) for part, r in rows.items()}, "rows": rows}


def humanoid_summary(rows):
    summary = {}
    for b in ("bnb", "scip"):
        res = [r[b] for r in rows if "gap" in r[b]]
        if not res:
            continue
        g = np.array([x["gap"] for x in res])
        summary[b] = {"instances": len(res), "median_gap": float(np.median(g)),
                      "le_1pct": float(np.mean(g <= 0.01)), "le_10pct": float(np.mean(g <= 0.10)),
                      "le_50pct": float(np.mean(g <= 0.50)), "le_100pct": float(np.mean(g <= 1.0)),
                      "median_gap_trace_3s": float(np.median([x["gap_trace_3s"] for x in res])),
                      "median_time": float(np.median([x["time"] for x in res])),
                      "max_time": float(max(x["time"] for x in res)),
                      "median_nodes": float(np.median([x["nodes"] for x in res])),
                      "check_failures": sum(not x["check_ok"] for x in res)}
    ratios = [r["bnb"]["gap"] / r["scip"]["gap"] for r in rows
              if "gap" in r["bnb"] and "gap" in r["scip"] and 0 < r["scip"]["gap"] < np.inf
              and np.isfinite(r["bnb"]["gap"])]
    if ratios:
        summary["bnb_over_scip_gap_median_ratio"] = float(np.median(ratios))
        summary["ratio_pairs"] = len(ratios)
    return summary


def print_humanoid(h):
    size, ref = h["size"], h["reference_size"]
    print(f"\nhumanoid MIQP: {size['rows']} rows, {size['columns']} columns "
          f"({size['fixed_columns']} fixed), {size['binaries']} binaries; reference "
          f"{ref['rows']} rows, {ref['columns']} columns, {ref['binaries']} binaries: "
          + ", ".join(f"{k} {'ok' if size[k] == ref[k] else 'DIFFERS'}" for k in ref))
    table = [{"solver": b, "set": part, **s[b]} for b in ("bnb", "scip")
             for part, s in h["summary"].items() if b in s]
    print_table(table, ["solver", "set", "instances", "median_gap", "le_1pct", "le_10pct",
                        "le_50pct", "le_100pct", "median_gap_trace_3s", "median_time",
                        "max_time", "median_nodes", "check_failures"],
                f"humanoid, gap {GAP:.0%}, time limit {h['limit']:g} s (gap = Result.gap at "
                f"stop; tuned: seed {h['seed']}, held-out: seed {h['heldout_seed']})")
    for part, rows in h["rows"].items():
        s = h["summary"][part]
        for b in ("bnb", "scip"):
            skipped = [r[b]["skipped"] for r in rows if "skipped" in r[b]]
            if skipped:
                print(f"{part}: {b} refused {len(skipped)} instance(s): {skipped[0]}")
            over = [r[b]["time"] for r in rows if r[b].get("time", 0) > 1.5 * h["limit"]]
            if over:
                print(f"{part}: {b} overran the {h['limit']:g} s limit on {len(over)} "
                      f"instance(s) (up to {max(over):.1f} s): gap is at its stop, "
                      f"median_gap_trace_3s at the limit")
        if "bnb_over_scip_gap_median_ratio" in s:
            print(f"{part}: median gap ratio bnb/scip {s['bnb_over_scip_gap_median_ratio']:.3g} "
                  f"({s['ratio_pairs']} pairs)")
    t = h["thesis_fig_5_5"]
    print(f"thesis Fig. 5-5 (Gurobi, 3 s): {t['gap_above_1']} of ~{t['samples']} samples "
          f"({t['share_gap_above_1']:.1%}) had a gap > 1, the rest a histogram over [0, 1] "
          f"(no median printed); here the share with gap > 1 is "
          + "; ".join(f"{part} " + ", ".join(f"{b} {1 - s[b]['le_100pct']:.0%}"
                                             for b in ("bnb", "scip") if b in s)
                      for part, s in h["summary"].items()))


def print_suite(cls, parts, heldout):
    table = [{"solver": b, "set": part, **parts[part]["summary"][b]}
             for b in SOLVERS for part in parts if b in parts[part]["summary"]]
    print_table(table, ["solver", "set", "instances", "median_t_gap", "within_3s",
                        "median_gap_3s", "median_nodes"],
                f"cart-pole {cls}, horizon 20, gap {GAP:.0%} (held-out: seed {heldout})")
    for part in parts:
        summary = parts[part]["summary"]
        print(f"{part}: " + json.dumps({k: v for k, v in summary.items() if k not in SOLVERS},
                                       indent=1))


def print_one_step(one_step, heldout):
    table = []
    for cls, parts in one_step.items():
        for part, o in parts.items():
            for b in SOLVERS + ("scip_inplace", "gurobi_inplace", "bnb_session"):
                if b in o:
                    table.append({"class": cls, "set": part, "solver": b, "ticks": o["ticks"],
                                  **o[b], "rebuilds": o["inplace_rebuilds"].get(b)})
    print_table(table, ["class", "set", "solver", "ticks", "p50_ms", "p99_ms", "rebuilds"],
                f"one-step controller MIQP (horizon 1), solve time per tick (held-out: seed "
                f"{heldout}); *_inplace: one SCIP / Gurobi model updated in place "
                f"(bench.bnb.inplace), as bnb_session")
    for cls, parts in one_step.items():
        for part, o in parts.items():
            print(f"{cls} {part}: build p50 {o['build_p50_ms']:.2f} ms, changes per tick "
                  f"(median) {o['changes_per_tick_median']}, answers {o['bnb_statuses']}")


def run_workload(args) -> None:
    seed = secrets.randbits(32) if args.seed is None else args.seed
    print(f"workload seed {seed} (fresh instances every run; repeat with --seed {seed})", flush=True)
    counts = {k: args.instances for k in WORKLOAD_SUITES} if args.instances else None
    env = {"cpus": os.cpu_count(), "loadavg_start": os.getloadavg()}
    w = workload(seed, args.quick, tuple(args.suites or WORKLOAD_SUITES), counts,
                 mode_rows=None if args.mode_rows is None else args.mode_rows == "on")
    env["loadavg_end"] = os.getloadavg()
    w["env"] = env
    print_workload(w)
    print(f"workload seed {seed}")
    print(f"wrote {write_json('bnb-workload', w)}")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench.bnb")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--instances", type=int, default=None)
    ap.add_argument("--friction", action="store_true", help="also the 160-binary friction class")
    ap.add_argument("--ticks", type=int, default=None, help="one-step controller solves")
    ap.add_argument("--humanoid", action="store_true", help="only the humanoid MIQPs (issue #3)")
    ap.add_argument("--workload", action="store_true",
                    help="only the suite on LVIS's own state distribution (bench.bnb.workload)")
    ap.add_argument("--seed", type=int, default=None, metavar="S",
                    help="--workload: seed of its instances (default: a fresh one, printed)")
    ap.add_argument("--suites", nargs="+", choices=list(WORKLOAD_SUITES), default=None,
                    help="--workload: only these suites")
    ap.add_argument("--restrict", action="store_true",
                    help="--workload: only the primal-heuristics study (lvis.restrict)")
    ap.add_argument("--mode-rows", choices=("on", "off"), default=None,
                    help="--workload: MIQPs with or without add_horizon's contact-mode rows "
                         "(default: lvis.trajopt.mode_rows_default)")
    add_heldout_arg(ap)
    args = ap.parse_args(argv)
    if not args.workload and (args.restrict or args.suites or args.seed is not None
                              or args.mode_rows is not None):
        ap.error("--seed, --suites, --restrict and --mode-rows belong to --workload")
    if args.restrict and args.mode_rows is not None:
        ap.error("--mode-rows applies to the workload suite, not to --restrict")
    if args.seed is not None and args.seed < 0:
        ap.error(f"--seed must be an integer >= 0, not {args.seed}")
    if args.instances is not None and args.instances < 1:
        ap.error(f"--instances must be >= 1, not {args.instances}")
    if args.workload and args.restrict:
        seed = secrets.randbits(32) if args.seed is None else args.seed
        print(f"workload seed {seed} (repeat with --seed {seed})", flush=True)
        h = heuristics(seed, tuple(args.suites or WORKLOAD_SUITES),
                       count=args.instances or (2 if args.quick else 4),
                       reference=20.0 if args.quick else 60.0)
        print_heuristics(h)
        print(f"wrote {write_json('bnb-restrict', h)}")
        return
    if args.workload:
        run_workload(args)
        return
    held = heldout_seed(args.heldout_seed)
    out = Path(__file__).resolve().parents[1] / "results" / "bnb.json"
    if args.humanoid:
        env = {"cpus": os.cpu_count(), "loadavg_start": os.getloadavg(),
               "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")}
        h = humanoid(args.instances or (4 if args.quick else 10), held)
        env["loadavg_end"] = os.getloadavg()
        h["env"] = env
        print_humanoid(h)
        out = out.with_name("bnb-humanoid.json")
        out.parent.mkdir(exist_ok=True)
        out.write_text(json.dumps(h, indent=1, default=float))
        print(f"wrote {out}")
        return
    count = args.instances or (6 if args.quick else 20)
    cap = 15.0 if args.quick else 60.0
    ticks = args.ticks or (60 if args.quick else 300)
    env = {"cpus": os.cpu_count(), "loadavg_start": os.getloadavg(),
           "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")}
    results = {"quick": args.quick, "cap": cap, "env": env, "heldout_seed": held}
    classes = {"frictionless": (cartpole_frictionless_instance, 1, SOLVERS)}
    if args.friction:
        classes["friction"] = (cartpole_instance, 2, ("bnb", "scip"))
    for cls, (make, seed, solvers) in classes.items():
        rows = suite(make, count, cap, seed, held, seed, solvers)
        results[cls] = {part: {"summary": summarise(r, solvers), "rows": r}
                        for part, r in rows.items()}
    # tuned states: default_rng(5) as ever; held-out: one stream per class
    results["one_step"] = {}
    for k, (cls, frictionless) in enumerate((("frictionless", True), ("friction", False))):
        rngs = {TUNED: np.random.default_rng(5), HELDOUT: heldout_rng(held, 5, k)}
        results["one_step"][cls] = {
            part: one_step_ticks([draw_state(rng) for _ in range(ticks)], frictionless)
            for part, rng in rngs.items()}
    env["loadavg_end"] = os.getloadavg()
    for cls in classes:
        print_suite(cls, results[cls], held)
    print_one_step(results["one_step"], held)
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=1, default=float))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
