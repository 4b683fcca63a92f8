"""The shifted-plan warm start on DAgger's own states (issue 22: re-use between consecutive
DAgger states).

    python -m bench.lvis.shifted [--suites cartpole humanoid] [--rollouts R] [--steps K]
                                 [--heldout-seed S]

Each rollout is DAgger's (``lvis.dagger``, thesis 5.3.5): from the nominal state pushed by a
velocity of the model's evaluation grid, at every step the expert makes one sample, then the
expert's first input or the learned controller's is applied at random (probability 1/2) on the
re-linearised plant, until ``K`` steps, a tilt past pi/4 or a failure. At each visited state the
sample is made twice on the same MIQP, with the sample path's defaults
(``SampleConfig.for_model``, 3 s on the CPU clock): **without** (the LQR and learned rollouts,
as before) and **with** the previous state's plan one step on (``lvis.sample.ShiftedPlan``); the
rollout follows the "with" samples, as DAgger does. The learned controller is the shipped
cart-pole net's LVIS; the humanoid has no shipped net, so there the LQR is both the warm start
and the non-expert action. Per suite and seed: states, share within 1 %, median gap, median
J_ub with / without, share of states where the shifted plan seeded the solve and where it
lowered J_ub by more than 1 %, CPU per sample, and samples that failed their checks (recorded
with their state; the rollout ends there, as in DAgger). Seed 102 is the one the tracking form of the
controller was chosen on (tuned); the held-out seed is fresh every run.

Prints a table and writes bench/results/lvis_shifted.json.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from bench.bnb.workload import make_suite
from bench.report import (HELDOUT, TUNED, add_heldout_arg, heldout_seed, median,
                          print_table, write_json)
from contactmip.contact import Simulator
from contactmip.lvis.dagger import advance
from contactmip.lvis.errors import NoContactModeError, SampleCheckError
from contactmip.lvis.sample import SampleConfig, make_sample_and_plan

TUNED_SEED = 102


def rollout(suite, cfg: SampleConfig, rng, steps: int) -> list[dict]:
    """One DAgger rollout (module doc): a row per visited state, both samples."""
    cm, L = suite.cm, suite.lqr
    learned = suite.net
    x = cm.x_star.copy()
    x[list(suite.push_index)] += suite.pushes[int(rng.integers(len(suite.pushes)))]
    plant = Simulator(cm, dt=cm.dt, relinearize=True)
    plan, rows = None, []
    for k in range(steps):
        c0 = time.process_time()
        try:
            a, _ = make_sample_and_plan(cm, x, cfg, L, learned=learned, key=f"a{k}")
            c1 = time.process_time()
            b, plan_b = make_sample_and_plan(cm, x, cfg, L, learned=learned, key=f"b{k}",
                                             previous=plan)
        except SampleCheckError as err:  # as DAgger does: recorded, and the rollout ends
            rows.append({"step": k, "x0": x.tolist(), "has_previous": plan is not None,
                         "check_failed": str(err)})
            break
        rows.append({"step": k, "x0": x.tolist(), "gap_without": a.gap, "gap_with": b.gap, "ub_without": a.J_ub,
                     "ub_with": b.J_ub, "lb_without": a.J_lb, "lb_with": b.J_lb,
                     "seeded_by": b.warm_start, "has_previous": plan is not None,
                     "cpu_without": c1 - c0, "cpu_with": time.process_time() - c1})
        plan = plan_b
        try:
            u_l = (learned or L)(x)
        except NoContactModeError:
            u_l = None
        expert = (rng.random() < 0.5 or u_l is None) and np.isfinite(b.u).all()
        u = np.array(b.u) if expert else u_l
        x = None if u is None else advance(cm, plant, x, u, np.pi / 4)
        if x is None:
            break
    return rows


def summarise(suite: str, part: str, seed: int, rows: list[dict]) -> dict:
    failed = [r for r in rows if "check_failed" in r]
    has = [r for r in rows if r["has_previous"] and "check_failed" not in r]  # the first
    # state of a rollout has no plan
    gw = np.array([r["gap_without"] for r in has])
    gs = np.array([r["gap_with"] for r in has])
    uw = np.array([r["ub_without"] for r in has])
    us = np.array([r["ub_with"] for r in has])
    ok = np.isfinite(uw) & np.isfinite(us)
    return {"suite": suite, "part": part, "seed": seed, "states": len(has),
            "within_1pct_without": float(np.mean(gw <= 0.01)) if has else None,
            "within_1pct_with": float(np.mean(gs <= 0.01)) if has else None,
            "median_gap_without": median(gw), "median_gap_with": median(gs),
            "median_ub_ratio": median(us[ok] / uw[ok]) if ok.any() else None,
            "seeded_by_shifted": float(np.mean([r["seeded_by"] == "shifted" for r in has]))
            if has else None,
            "ub_lower_by_1pct": float(np.mean(us[ok] < 0.99 * uw[ok])) if ok.any() else None,
            "ub_higher_by_1pct": float(np.mean(us[ok] > 1.01 * uw[ok])) if ok.any() else None,
            "no_incumbent_without": int(np.sum(~np.isfinite(uw))),
            "no_incumbent_with": int(np.sum(~np.isfinite(us))),
            "cpu_per_sample": median([r["cpu_with"] for r in has]),
            "check_failed": len(failed)}


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suites", nargs="+", choices=("cartpole", "humanoid"),
                    default=["cartpole", "humanoid"])
    ap.add_argument("--rollouts", type=int, default=None, help="per suite and seed "
                    "(default: cart-pole 4, humanoid 2)")
    ap.add_argument("--steps", type=int, default=None, help="per rollout "
                    "(default: cart-pole 20, humanoid 10)")
    add_heldout_arg(ap)
    args = ap.parse_args(argv)
    for name in ("rollouts", "steps"):
        v = getattr(args, name)
        if v is not None and v < 1:
            ap.error(f"--{name} must be >= 1, not {v}")
    return args


def main(argv=None) -> int:
    args = parse(argv)
    held = heldout_seed(args.heldout_seed)
    summaries, data = [], {}
    for name in args.suites:
        suite = make_suite(name)
        cfg = SampleConfig.for_model(suite.cm, clock="cpu")
        R = args.rollouts or (4 if name == "cartpole" else 2)
        K = args.steps or (20 if name == "cartpole" else 10)
        for part, seed in ((TUNED, TUNED_SEED), (HELDOUT, held)):
            rng = np.random.default_rng(seed)
            rows = []
            for r in range(R):
                rows += [{"rollout": r, **row} for row in rollout(suite, cfg, rng, K)]
                print(f"{name} {part} rollout {r}: {len(rows)} states", flush=True)
            data[f"{name}/{part}"] = rows
            summaries.append(summarise(name, part, seed, rows))
    print_table(summaries, ["suite", "part", "seed", "states", "within_1pct_without",
                            "within_1pct_with", "median_gap_without", "median_gap_with",
                            "median_ub_ratio", "seeded_by_shifted", "ub_lower_by_1pct",
                            "ub_higher_by_1pct", "no_incumbent_without", "no_incumbent_with",
                            "cpu_per_sample", "check_failed"],
                "samples without / with the shifted plan (3 s CPU, the sample defaults)")
    print(f"held-out seed {held}")
    write_json("lvis_shifted", {"heldout_seed": held,
                                     "tuned_seed": TUNED_SEED, "summary": summaries,
                                     "rows": data})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
