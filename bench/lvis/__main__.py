"""LVIS benchmark (issue #8 targets): sample quality per back-end, the one-step controller's
latency, and, given a run directory, the statistics of its training samples.

    python -m bench.lvis --quick [--run RUN]

- Samples: states from the DAgger distribution (q ~ 0.5 N(0,1), v ~ sigma N(0,1), sigma cycling
  5 / 0.5 / 0.05; seeded), each solved with a 3 s limit and a 1 % gap: the fraction within 1 %,
  the median gap, samples per hour per core (one thread per sample). The cart-pole's N = 20
  MIQP has 424 columns, beyond Gurobi's pip licence (200), so Gurobi is compared with SCIP and
  bnb on the same states at N = 8 (192 columns, 192 rows), the longest horizon it admits.
- Latency: LVIS and MPC + LQR ticks along closed-loop runs on the re-linearised plant, p50/p99.

Both run on two sets side by side: "tuned" (the DAgger states of ``--seed`` and the thesis'
evaluation grid, which the settings were measured on) and "held-out" (as many DAgger states,
and states uniform in the grid's box, from a fresh seed printed at the start and written to the
JSON; ``--heldout-seed S`` reproduces a run).

Prints tables and writes bench/results/lvis.json.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from bench.report import (HELDOUT, TUNED, add_heldout_arg, heldout_rng, heldout_seed, median,
                          print_table, write_json)
from contactmip.contact import Simulator
from contactmip.lvis.collect import model_by_name
from contactmip.lvis.controllers import lvis_controller, mpc_lqr_controller
from contactmip.lvis.dagger import initial_state
from contactmip.lvis.evaluate import dataset_stats, grid_states
from contactmip.lvis.nets import MLP
from contactmip.lvis.sample import SampleConfig, make_sample
from contactmip.mip import BackendUnavailable, backend_available


def states(count: int, rng, cm) -> list[np.ndarray]:
    return [initial_state(cm, rng, 0.5, (5.0, 0.5, 0.05)[i % 3]) for i in range(count)]


def box_states(count: int, rng, cm) -> np.ndarray:
    """States at rest position with velocities uniform in the evaluation grid's box (cart
    velocity in [-8, 8] m/s, pole velocity in [-pi, pi] rad/s)."""
    X = np.zeros((count, cm.nx))
    X[:, 2] = rng.uniform(-8, 8, count)
    X[:, 3] = rng.uniform(-np.pi, np.pi, count)
    return X


def sample_quality(X, backend: str, N: int | None, time_limit: float = 3.0) -> dict:
    cm, L = model_by_name("cartpole")
    cfg = SampleConfig(time_limit=time_limit, gap=0.01, backend=backend, N=N)
    rows, t0 = [], time.perf_counter()
    for x in X:
        try:
            s = make_sample(cm, x, cfg, L, key="bench")
        except BackendUnavailable as err:
            return {"backend": backend, "N": N, "skipped": str(err)}
        rows.append(s)
    wall = time.perf_counter() - t0
    gaps = np.array([s.gap for s in rows if s.usable])
    return {"backend": backend, "N": N or cm.horizon, "samples": len(rows),
            "within_1pct": float(np.mean(gaps <= 0.01)), "median_gap": float(np.median(gaps)),
            "median_solve_s": median([s.solve_time for s in rows]),
            "samples_per_hour_per_core": len(rows) / wall * 3600.0,
            "gaps": gaps.tolist()}


def latency(cm, controller, X, seconds: float) -> dict:
    plant = Simulator(cm, dt=0.01, relinearize=True)
    for x0 in X:
        x = np.array(x0, float)
        for _ in range(int(seconds / 0.01)):
            u = cm.clip_input(controller(x))
            try:
                x = plant.step(x, u, check_penetration=False).x_next
            except Exception:  # noqa: BLE001 -- a failed plant step only ends this run
                break
    lat = np.array(controller.latency) * 1e3
    return {"controller": controller.name, "ticks": int(lat.size),
            "p50_ms": float(np.median(lat)), "p99_ms": float(np.percentile(lat, 99)),
            "max_ms": float(lat.max())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.lvis", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer states (about 3 minutes)")
    ap.add_argument("--run", help="run directory: add its training samples' statistics and "
                                  "time its learned controller")
    ap.add_argument("--seed", type=int, default=0, help="seed of the tuned DAgger states")
    add_heldout_arg(ap)
    args = ap.parse_args(argv)
    held = heldout_seed(args.heldout_seed)
    cm, L = model_by_name("cartpole")
    n = 6 if args.quick else 30
    X = {TUNED: states(n, np.random.default_rng(args.seed), cm),
         HELDOUT: states(n, heldout_rng(held, 0), cm)}

    if args.run:
        from contactmip.lvis.run import RunDir
        run = RunDir(args.run)
        net = run.nets()["cost"]
    else:  # latency does not depend on the weights' values
        m = MLP(4)
        m.set_scales(np.eye(4), np.ones((4, 1)) * 1e3)
        net = m.numpy()
    G = grid_states(cm, 11)[:: (11 if args.quick else 3)]
    starts = {TUNED: G, HELDOUT: box_states(len(G), heldout_rng(held, 1), cm)}
    seconds = 1.0 if args.quick else 4.0
    lat = [{"set": part, **latency(cm, make(), S, seconds)} for make in
           (lambda: lvis_controller(cm, net), lambda: mpc_lqr_controller(cm, L))
           for part, S in starts.items()]
    print_table(lat, ["controller", "set", "ticks", "p50_ms", "p99_ms", "max_ms"],
                f"One-step controller latency per tick (target p99 <= 1 ms; tuned: the "
                f"evaluation grid, held-out: seed {held})")

    configs = [("scip", None)] + ([("bnb", None)] if backend_available("bnb") else [])
    configs += [(b, 8) for b in ("scip", "bnb", "gurobi") if backend_available(b)]
    runs = [{"set": part, **sample_quality(X[part], b, N)} for b, N in configs for part in X]
    print_table(runs, ["backend", "N", "set", "samples", "within_1pct", "median_gap",
                       "median_solve_s", "samples_per_hour_per_core", "skipped"],
                f"Sample quality, {n} DAgger-distribution states per set, 3 s limit, 1 % gap "
                f"(tuned: --seed {args.seed}, held-out: seed {held})")
    out = {"quick": args.quick, "seed": args.seed, "heldout_seed": held, "latency": lat,
           "samples": runs}
    if args.run:
        out["run"] = {"path": args.run, **dataset_stats(run.dataset.samples(), run.events())}
        print_table([out["run"]], ["samples", "within_1pct", "median_gap", "median_solve_time",
                                   "samples_per_hour_per_core", "backends", "wall_minutes"],
                    "Training samples of the run")
    print(f"\nwrote {write_json('lvis', out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
