"""The cart-pole with the wall distance as a parameter (thesis 5.5, issue 24): the grid per
distance per controller, trained and untrained distances, and Fig. 5-14's cut-off slope.

    python -m bench.lvis.walls --run RUN [--grid 9] [--distances 0.4 0.5 1.0 2.0 2.5]
    python -m bench.lvis.walls --minutes 45 [--out RUN]      # trains first, one worker

Runs `contactmip lvis eval --run RUN --wall-distance ...` (the 5.4.1 grid of LVIS, MPC + LQR
and the policy net at each distance, and Fig. 5-14 with fresh MIQP samples drawn from the
held-out seed, printed first) and reports the stabilised counts per distance, which of them
were inside the trained range, and the cut-off slope fitted from the learned cost against the
horizon line d = T |v| (T = N h = 0.5 s; issue target: within 20 %). CPU seconds beside wall
ones. The evaluation folder (eval.json and figures) goes to bench/results/lvis-walls/, the
summary to bench/results/lvis_walls.json.
"""
from __future__ import annotations

import argparse
import json
import time

from bench.report import RESULTS, add_heldout_arg, heldout_seed, print_table, write_json
from contactmip.app.cli import main as cli

TRAIN = ["--model", "cartpole", "--vary", "wall_distance", "--workers", "1", "--clock", "cpu",
         "--time-limit", "3", "--rollouts", "6", "--steps", "30", "--batch-size", "16",
         "--seed", "0", "--quiet"]
TARGET = 0.2  # issue 24: fitted slope within 20 % of the horizon's


def parse(argv=None):
    p = argparse.ArgumentParser(prog="python -m bench.lvis.walls", description=__doc__.split(
        "\n\n")[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--run", help="a run trained with --vary wall_distance (or a shipped name)")
    g.add_argument("--minutes", type=float, help="train first, for this many minutes")
    p.add_argument("--out", default=str(RESULTS / "lvis-walls-run"),
                   help="run directory when training")
    p.add_argument("--grid", type=int, default=9)
    p.add_argument("--distances", type=float, nargs="+", default=[0.4, 0.5, 1.0, 2.0, 2.5])
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--fig-samples", type=int, default=24)
    add_heldout_arg(p)
    return p.parse_args(argv)


def _timed(argv) -> tuple[int, float, float]:
    w, c = time.perf_counter(), time.process_time()
    code = cli(argv)
    return code, time.perf_counter() - w, time.process_time() - c


def main(argv=None) -> int:
    args = parse(argv)
    seed = heldout_seed(args.heldout_seed)
    timing = {}
    run = args.run
    if run is None:
        code, wall, cpu = _timed(["lvis", "train", *TRAIN, "--minutes", str(args.minutes),
                                  "--out", args.out])
        if code:
            return code
        timing["train"] = {"wall_s": wall, "cpu_s_this_process": cpu}
        run = args.out
    out = RESULTS / "lvis-walls"
    code, wall, cpu = _timed(["lvis", "eval", "--run", run, "--out", str(out), "--grid",
                              str(args.grid), "--seconds", str(args.seconds), "--workers",
                              str(args.workers), "--slice-samples", "0", "--wall-distance",
                              *map(str, args.distances), "--fig-samples",
                              str(args.fig_samples), "--fig-seed", str(seed)])
    if code:
        return code
    # with --workers 1 the grid runs in this process; with more, in the pool's (not counted)
    timing["eval"] = {"wall_s": wall, "cpu_s_this_process": cpu, "workers": args.workers}
    summary = json.loads((out / "eval.json").read_text())["summary"]
    n = args.grid ** 2
    rows = [{"distance": e["value"], "trained": "yes" if e["trained"] else "no",
             **{c: f"{s['stabilised']}/{n}" for c, s in e["controllers"].items()}}
            for e in summary["environments"]]
    names = list(summary["environments"][0]["controllers"])
    print_table(rows, ["distance", "trained", *names],
                f"stabilised of {n} per wall distance (grid {args.grid}, {args.seconds:g} s)")
    f = summary.get("fig5_14")
    verdict = None
    if f is not None:
        verdict = bool(f["relative_error"] <= TARGET)
        print(f"\nFig. 5-14 cut-off: d = {f['slope']:.3f} |v| from {f['cutoff_points']} "
              f"velocities (margin {f['margin']:g}); horizon line d = {f['horizon']:g} |v|: "
              f"{100 * f['relative_error']:.1f} % off (target <= {100 * TARGET:g} %: "
              f"{'met' if verdict else 'missed'})")
        print(f"fresh samples (held-out seed {f['fresh_seed']}): {f['fresh_samples']} usable; "
              f"learned cost inside [J_lb, J_ub] for {f['learned_within_interval']}, below "
              f"{f['learned_below_lower']}, above {f['learned_above_upper']}")
    print(f"timing: {json.dumps(timing)}")
    path = write_json("lvis_walls", {"run": run, "heldout_seed": seed, "grid": args.grid,
                                     "seconds": args.seconds, "summary": summary,
                                     "slope_target": TARGET, "slope_met": verdict,
                                     "timing": timing, "eval_dir": str(out)})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
