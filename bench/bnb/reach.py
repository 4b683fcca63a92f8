"""Before / after the reachable-set bounds of the horizon MIQP (issue 22), on sampled states.

States are drawn as LVIS samples them: a push (DAgger's initial-state noise: cart-pole
``q ~ 0.5 N(0, 1)``, ``v ~ sigma N(0, 1)``, sigma in (5, 0.5, 0.05); humanoid the nominal
posture with velocity noise sigma in (0.3, 0.6, 0.9)), then 0..10 steps of the LQR controller on
the re-linearised plant (the state at a random step of the recovery). Per state, one MIQP per
variant of ``add_horizon`` (``box``: the boxes of the velocity bounds; ``reach``: tightened by
``contactmip.contact.reach``; ``reach+gaps``: with bounded gap columns), each with the same
rollout warm start: binaries fixed, median big-M, the root relaxation's optimum (Clarabel, all
binaries relaxed), SCIP's bound and incumbent after 3 s of CPU time (``timing/clocktype`` 1) and
the gap. Prints a table and writes bench/results/reach.json. A fresh seed per run (printed);
``--seed S`` repeats one.

    python -m bench.bnb.reach [--humanoid N] [--cartpole N] [--limit 3] [--seed S]
"""
from __future__ import annotations

import argparse
import json
import secrets
import time
from functools import partial
from unittest import mock

import numpy as np

from bench.report import RESULTS, machine, print_table

VARIANTS = {"box": {"bounds": "box"}, "reach": {"bounds": "reach"},
            "reach+gaps": {"bounds": "reach", "gap_vars": True}}


def models():
    from contactmip.contact import CartPoleConfig, HumanoidConfig, cartpole, humanoid
    from contactmip.contact.lqr import lqr

    out = {}
    for name, cm in (("cartpole", cartpole(CartPoleConfig())), ("humanoid", humanoid(HumanoidConfig()))):
        out[name] = (cm, lqr(cm))
    return out


def draw_states(name, cm, ctrl, count, rng, tries=50):
    """``count`` states: a push, then a random number of LQR steps on the re-linearised plant."""
    from contactmip.contact import ContactError, Simulator
    from contactmip.lvis.dagger import initial_state

    plant = Simulator(cm, relinearize=True)
    sigmas = (5.0, 0.5, 0.05) if name == "cartpole" else (0.3, 0.6, 0.9)
    states = []
    while len(states) < count:
        sigma = sigmas[len(states) % len(sigmas)]
        for _ in range(tries):
            if name == "cartpole":
                x = initial_state(cm, rng, 0.5, sigma)
            else:
                x = cm.x_star.copy()
                x[cm.n:] += sigma * rng.standard_normal(cm.n)
            try:
                for _ in range(int(rng.integers(0, 11))):
                    x = plant.step(x, cm.clip_input(ctrl(x)), check_penetration=False).x_next
                cm.check_state(x)
                if name == "cartpole" and abs(x[1]) > np.pi / 4:
                    continue
                if (cm.gaps(x) < -cm.penetration_tol).any():
                    continue
            except ContactError:
                continue
            states.append(x)
            break
        else:
            raise RuntimeError(f"{name}: no usable state in {tries} draws")
    return states


def build(cm, ctrl, x0, options):
    """``build_trajopt`` with the given ``add_horizon`` options, and its rollout warm start."""
    from contactmip.contact import add_horizon
    from contactmip.lvis import trajopt

    t0 = time.process_time()
    with mock.patch.object(trajopt, "add_horizon", partial(add_horizon, **options)):
        P = trajopt.build_trajopt(cm, x0, lqr_ctrl=ctrl)
    build_s = time.process_time() - t0
    _, ws, cost, _ = P.best_warm_start({"lqr": ctrl, "zero": lambda x: np.zeros(cm.nu)})
    return P, ws, cost, build_s


def measure(cm, ctrl, x0, options, limit):
    from contactmip.mip import solve
    from contactmip.mip.convex import solve_relaxation
    from contactmip.mip.result import relative_gap

    P, ws, ws_cost, build_s = build(cm, ctrl, x0, options)
    std = P.model.compile()
    z = P.horizon.z.idx.reshape(-1)
    root = solve_relaxation(std)
    r = solve(std, "scip", time_limit=limit, gap=0.01, warm_start=ws,
              settings={"params": {"timing/clocktype": 1}})
    R = P.horizon.reach
    return {"binaries": int(z.size), "fixed": int((std.lb[z] == std.ub[z]).sum()),
            "median_M": float(np.median(std.bigm.M)), "build_cpu_s": build_s,
            "reach_lps": R.lps if R else 0, "root": root.objective, "warm_cost": ws_cost,
            "bound": r.bound, "incumbent": r.objective, "gap": relative_gap(r.objective, r.bound),
            "status": r.status, "nodes": r.nodes, "check_ok": r.check(tol=1e-4).ok}


def summary(rows):
    out = []
    for name in sorted({r["model"] for r in rows}):
        for v in VARIANTS:
            rs = [r[v] for r in rows if r["model"] == name]
            med = {k: float(np.median([x[k] for x in rs])) for k in
                   ("fixed", "median_M", "build_cpu_s", "root", "bound", "incumbent", "gap")}
            out.append({"model": name, "variant": v, "states": len(rs), **med,
                        "le_1pct": float(np.mean([x["gap"] <= 0.01 for x in rs])),
                        "check_failures": sum(not x["check_ok"] for x in rs)})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench.bnb.reach", description=__doc__.split("\n")[0])
    ap.add_argument("--humanoid", type=int, default=20, metavar="N", help="humanoid states")
    ap.add_argument("--cartpole", type=int, default=20, metavar="N", help="cart-pole states")
    ap.add_argument("--limit", type=float, default=3.0, help="SCIP CPU seconds per MIQP")
    ap.add_argument("--seed", type=int, default=None, help="repeat a run (default: fresh)")
    ap.add_argument("--out", default=str(RESULTS / "reach.json"))
    a = ap.parse_args(argv)
    for flag in ("humanoid", "cartpole"):
        if getattr(a, flag) < 0:
            ap.error(f"--{flag} must be >= 0")
    if not a.limit > 0:
        ap.error("--limit must be > 0")
    seed = secrets.randbits(32) if a.seed is None else a.seed
    print(f"seed {seed} (repeat with --seed {seed})", flush=True)
    rows, todo = [], []
    for k, (name, (cm, ctrl)) in enumerate(models().items()):
        states = draw_states(name, cm, ctrl, getattr(a, name), np.random.default_rng([seed, k]))
        todo += [(i, name, cm, ctrl, x0) for i, x0 in enumerate(states)]
    todo.sort(key=lambda t: t[0])  # the two models interleaved, so a cut run has both
    for i, name, cm, ctrl, x0 in todo:
        row = {"model": name, "state": i, "x0": x0.tolist()}
        for v, opts in VARIANTS.items():
            row[v] = measure(cm, ctrl, x0, opts, a.limit)
        rows.append(row)
        write(a.out, seed, a.limit, rows)
        print(name, i, {v: (row[v]["fixed"], round(row[v]["root"], 2), round(row[v]["bound"], 2),
                            round(row[v]["incumbent"], 1)) for v in VARIANTS}, flush=True)
    print_table(summary(rows), ["model", "variant", "states", "fixed", "median_M",
                                "build_cpu_s", "root", "bound", "incumbent", "gap", "le_1pct",
                                "check_failures"],
                f"median per state; SCIP {a.limit:g} s CPU, gap limit 1 %, seed {seed}")
    print(f"wrote {a.out}")


def write(path, seed, limit, rows):
    """The JSON so far (rewritten after every state, so an interrupted run keeps its rows)."""
    RESULTS.mkdir(exist_ok=True)
    with open(path, "w") as f:
        json.dump({"seed": seed, "limit": limit, "machine": machine(), "summary": summary(rows),
                   "rows": rows}, f, indent=1, default=float)


if __name__ == "__main__":
    main()
