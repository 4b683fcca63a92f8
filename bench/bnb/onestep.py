"""The humanoid's one-step controller MIQP (thesis 5.3.4) per tick, over the ticks of pushed
rollouts: ``python -m bench.bnb.onestep [--ticks 300] [--seed S] [--limit 10]``.

States: the humanoid from its nominal posture pushed (base lateral velocity ~ U[-1.5, 1.5] m/s,
angular velocity ~ U[-pi, pi] rad/s, the box of the thesis' evaluation grid), driven by its LQR
on the re-linearised plant at 100 Hz; a rollout ends after 1.5 s, where its plant step fails, or
where the robot falls (base 0.2 m below nominal or tilted beyond 0.5 rad), and the next push
follows until ``--ticks`` states are collected. The seed is fresh each run (printed, in the JSON): the
instances are held out from every setting chosen. Every tick is solved (MPC + LQR weights,
W = Q + S, g = 0) three ways, each with ``--limit`` seconds:

- ``warm``: one ``lvis.onestep.OneStepMIQP`` following the ticks (one Session, the previous
  tick's answer as start), split into linearisation, row update, search and re-check;
- ``cold``: a fresh ``OneStepMIQP`` per tick (template compiled, new Session);
- ``scip``: the horizon-1 MIQP built fresh by ``contact.add_horizon`` and solved by SCIP.

Every answer is to a 1e-6 gap; the table gives p50 / p99 per tick in wall-clock and in CPU
seconds of this process (the machine may be shared), the limit hits, and the largest cost
difference against SCIP where both proved the gap. Python's garbage is collected before each
timed solve, so no solver pays for another's (a solver's own garbage is still collected within
its ticks). JSON: bench/results/onestep.json.
"""
from __future__ import annotations

import argparse
import gc
import os
import time

import numpy as np

from bench.report import heldout_seed, print_table, write_json

GAP = 1e-6


def rollout_states(cm, L, rng, ticks: int, max_ticks: int = 150, fall=(0.2, 0.5)):
    """``ticks`` states of LQR rollouts from pushed starts (module doc), and the pushes."""
    from contactmip.contact import ContactError, Simulator

    j = cm.robot.joint_index
    sim = Simulator(cm, dt=0.01, relinearize=True)
    base = [j("base_z"), j("base_theta")]
    z0 = cm.x_star[base[0]]
    standing = lambda x: x[base[0]] >= z0 - fall[0] and abs(x[base[1]]) <= fall[1]  # noqa: E731
    states, pushes = [], []
    while len(states) < ticks:
        x0 = cm.x_star.copy()
        push = (rng.uniform(-1.5, 1.5), rng.uniform(-np.pi, np.pi))
        x0[cm.n + j("base_y")], x0[cm.n + j("base_theta")] = push
        x, steps = x0, 0
        while len(states) < ticks and steps < max_ticks and standing(x):
            try:
                cm.check_state(x)
                nxt = sim.step(x, cm.clip_input(L(x)), check_penetration=False).x_next
            except ContactError:
                break
            if not np.isfinite(nxt).all():
                break
            states.append(x)
            x, steps = nxt, steps + 1
        pushes.append({"push": push, "ticks": steps})
    return np.array(states), pushes


def fresh_miqp(cm, x, W):
    from contactmip.contact import add_horizon
    from contactmip.mip import Model

    m = Model("one-step", problem_class="contact")
    hz = add_horizon(m, cm.lcs(x), x, 1, contact_model=cm)
    m.add_cost_quadform(hz.x[1] - cm.x_star, W)
    m.add_cost_quadform(hz.u - cm.u_star, cm.R)
    return m.compile()


def pct(t, p):
    return 1e3 * float(np.percentile(t, p)) if len(t) else float("nan")


def main(argv=None):
    from contactmip.contact import HumanoidConfig, humanoid, lqr
    from contactmip.lvis.errors import NoContactModeError
    from contactmip.lvis.onestep import OneStepMIQP
    from contactmip.mip import solve

    ap = argparse.ArgumentParser(prog="python -m bench.bnb.onestep", description=__doc__.split("\n")[0])
    ap.add_argument("--ticks", type=int, default=300)
    ap.add_argument("--seed", "--heldout-seed", dest="seed", type=int, default=None,
                    help="rollout seed (default: fresh)")
    ap.add_argument("--limit", type=float, default=10.0, help="seconds per solve")
    ap.add_argument("--no-scip", action="store_true", help="skip the SCIP reference")
    args = ap.parse_args(argv)
    if args.ticks < 1 or not args.limit > 0:
        ap.error("--ticks must be >= 1 and --limit > 0")
    seed = heldout_seed(args.seed)
    load0 = os.getloadavg()
    cm = humanoid(HumanoidConfig())
    L = lqr(cm)
    W, g = cm.Q + L.S, np.zeros(cm.nx)
    states, pushes = rollout_states(cm, L, np.random.default_rng(seed), args.ticks)
    print(f"{len(states)} ticks from {len(pushes)} pushes; load average {load0}", flush=True)
    # what a process does once (SCIP's plug-ins, the compiled kernels) stays out of the table
    OneStepMIQP(cm, time_limit=args.limit).solve(cm.x_star, W, g, cm.R)
    warm = OneStepMIQP(cm, time_limit=args.limit)
    rec = {k: [] for k in ("warm", "cold", "scip")}
    cpu = {k: [] for k in rec}
    answers = {k: [] for k in rec}  # (status, cost) per tick
    parts = {k: [] for k in ("linearise", "update", "search", "check")}
    status = {k: {} for k in rec}
    nodes, diffs, signed = [], [], []
    for i, x in enumerate(states):
        costs = {}
        for name in ("warm", "cold", "scip"):
            if name == "scip" and args.no_scip:
                continue
            # the other solvers' garbage is collected outside the timed tick: the cold solve's
            # reference cycles had cost the next warm tick ~10 ms of collection (docs/tuning.md,
            # "One-step controller: tick costs")
            gc.collect()
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                if name == "scip":
                    r = solve(fresh_miqp(cm, x, W), "scip", gap=GAP, time_limit=args.limit)
                    st, cost = r.status, r.objective
                else:
                    ctl = warm if name == "warm" else OneStepMIQP(cm, time_limit=args.limit)
                    step = ctl.solve(x, W, g, cm.R)
                    st, cost = step.status, step.cost
                    if name == "warm":
                        nodes.append(step.nodes)
                        for k, v in step.times.items():
                            parts[k].append(v)
            except NoContactModeError as err:
                st, cost = type(err).__name__, np.nan
            rec[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
            status[name][st] = status[name].get(st, 0) + 1
            costs[name] = (st, cost)
            answers[name].append((st, float(cost)))
        if "scip" in costs and costs["scip"][0] == costs["warm"][0] == "optimal":
            ref = costs["scip"][1]
            diffs.append(abs(costs["warm"][1] - ref) / max(1.0, abs(ref)))
            signed.append((costs["warm"][1] - ref, ref))
        if i % 25 == 0:
            print(i, {k: (v[0], round(float(v[1]), 4), round(1e3 * rec[k][-1], 1))
                      for k, v in costs.items()}, flush=True)
    load1 = os.getloadavg()
    rows = [{"solver": k, "ticks": len(t), "p50_ms": pct(t, 50), "p99_ms": pct(t, 99),
             "max_ms": 1e3 * max(t) if t else None, "cpu_p50_ms": pct(cpu[k], 50),
             "cpu_p99_ms": pct(cpu[k], 99), "cpu_total_s": float(np.sum(cpu[k])),
             "statuses": " ".join(f"{s}:{c}" for s, c in sorted(status[k].items()))}
            for k, t in rec.items() if t]
    split = [{"part": k, "p50_ms": pct(v, 50), "p99_ms": pct(v, 99),
              "share": float(np.sum(v) / max(np.sum(rec["warm"]), 1e-12))}
             for k, v in parts.items()]
    print_table(rows, ["solver", "ticks", "p50_ms", "p99_ms", "max_ms", "cpu_p50_ms", "cpu_p99_ms",
                       "cpu_total_s", "statuses"],
                f"humanoid one-step MIQP per tick (seed {seed}, gap {GAP:g}, limit {args.limit:g} s; "
                f"load average {load0[0]:.2f} -> {load1[0]:.2f}; target p99 <= 10 ms, stretch 2 ms)")
    print_table(split, ["part", "p50_ms", "p99_ms", "share"], "warm tick: where the time goes")
    worst = signed[int(np.argmax(diffs))] if diffs else (np.nan, np.nan)
    print(f"warm nodes per tick: p50 {np.median(nodes):.0f}, p99 {np.percentile(nodes, 99):.0f}; "
          f"largest relative cost difference warm vs SCIP (both optimal, {len(diffs)} ticks): "
          f"{max(diffs) if diffs else float('nan'):.2e} (warm - SCIP = {worst[0]:.2e} at a "
          f"SCIP cost of {worst[1]:.4g})")
    path = write_json("onestep", {"seed": seed, "gap": GAP, "limit_s": args.limit,
                                  "load_avg": [load0, load1], "pushes": pushes, "rows": rows,
                                  "warm_split": split, "warm_nodes": nodes,
                                  "max_rel_cost_diff_vs_scip": max(diffs) if diffs else None,
                                  "tick_seconds": rec, "tick_cpu_seconds": cpu,
                                  "tick_answers": answers})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
