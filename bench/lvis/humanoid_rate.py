"""Humanoid DAgger throughput (issue 23): samples per CPU-hour and the median gap of a real run.

    python -m bench.lvis.humanoid_rate [--minutes M] [--workers 1 2] [--backends scip bnb]
                                       [--heldout-seed S]

Each (back-end, workers) cell is a fresh run directory trained for ``M`` minutes of wall clock
through ``RunConfig`` / ``train`` with the humanoid's DAgger set-up
(``DaggerConfig.for_model("humanoid")``), 3 s samples on the solver's CPU clock: ``scip``, and
``bnb`` with the humanoid's sample defaults (``SampleConfig.for_model``: restrictions for half
the limit). CPU time is this process's plus its reaped worker processes' (user + system), so the
rate is comparable on a loaded machine. The run's seed is fresh (printed first; ``--heldout-seed``
repeats it). The original: about 940 samples per CPU-hour (33,700 samples in about 36 h).

Prints a table and writes bench/results/lvis_humanoid_rate.json.
"""
from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.report import add_heldout_arg, heldout_seed, print_table, write_json
from contactmip.lvis.collect import LocalPool
from contactmip.lvis.dagger import DaggerConfig
from contactmip.lvis.run import RunConfig, RunDir, train
from contactmip.lvis.sample import SampleConfig

SAMPLES = {"scip": SampleConfig(time_limit=3.0, clock="cpu"),
           "bnb": SampleConfig(time_limit=3.0, clock="cpu", backend="bnb", restrict="all",
                               restrict_share=0.5)}


def cpu_seconds() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def measure(backend: str, workers: int, minutes: float, seed: int) -> dict:
    cfg = RunConfig(model="humanoid", seed=seed, sample=SAMPLES[backend],
                    dagger=DaggerConfig.for_model("humanoid"))
    with tempfile.TemporaryDirectory() as tmp:
        run = RunDir(Path(tmp) / "run", cfg)
        pool = LocalPool(workers)
        c0, t0 = cpu_seconds(), time.perf_counter()
        try:
            summary = train(run, minutes, pool, progress=False)
        finally:
            pool.close()
        cpu, wall = cpu_seconds() - c0, time.perf_counter() - t0
        samples = run.dataset.samples()
    gaps = np.array([s.gap for s in samples if s.usable])
    fails = sum(s.status == "check_failed" for s in samples)
    return {"backend": backend, "workers": workers, "samples": len(samples),
            "usable": int(gaps.size), "check_failed": int(fails),
            "iterations": summary["iteration"], "cpu_s": cpu, "wall_s": wall,
            "samples_per_cpu_hour": len(samples) / cpu * 3600.0,
            "samples_per_wall_hour": len(samples) / wall * 3600.0,
            "median_gap": float(np.median(gaps)) if gaps.size else float("nan"),
            "within_1pct": float(np.mean(gaps <= 0.01)) if gaps.size else float("nan"),
            "median_solve_s": float(np.median([s.solve_time for s in samples]))
            if samples else float("nan")}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--backends", nargs="+", choices=sorted(SAMPLES), default=["scip", "bnb"])
    add_heldout_arg(ap)
    args = ap.parse_args(argv)
    seed = heldout_seed(args.heldout_seed)
    rows = []
    for backend in args.backends:
        for w in args.workers:
            rows.append(measure(backend, w, args.minutes, seed % 2**31))
            print(rows[-1], flush=True)
    cols = ["backend", "workers", "samples", "usable", "check_failed", "cpu_s", "wall_s",
            "samples_per_cpu_hour", "samples_per_wall_hour", "median_gap", "within_1pct",
            "median_solve_s"]
    print_table(rows, cols, f"Humanoid DAgger throughput (seed {seed}, {args.minutes:g} min per "
                            f"cell; original ~940 samples per CPU-hour)")
    write_json("lvis_humanoid_rate", {"heldout_seed": seed, "minutes": args.minutes, "rows": rows})


if __name__ == "__main__":
    main()
