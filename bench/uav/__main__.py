"""UAV planner benchmark (thesis 3.3): the Fig. 3-6 protocol and the single scenes.

    python -m bench.uav            # Fig. 3-6: 20 worlds per bar; all scenes
    python -m bench.uav --quick    # a few minutes: 2 worlds per bar, 2 and 4 obstacles,
                                   # the Fig. 3-4 world in degrees 1, 3, 5, the Fig. 3-5 world
    python -m bench.uav --resume   # skip runs already in bench/results/uav-runs.jsonl

Every mixed-integer solve is to a proven 1 % gap (the original's), capped by --time-limit; a
world counts as solved when the gap is proven (a world whose regions do not join start and
goal counts as unsolved, as in the thesis). Times are whole planner calls (build, solve,
polish); IRIS is timed separately; a single-scene time under 1 s is the median of 11 calls.
Region rows use the planner's default, sampled-time cuts
(``contactmip.uav.cuts``); the thesis' SOS MISOCP (``method="sos"``) plans the same scenes and
the 7-region worlds in the same run (``sos_over_cuts``: its time over the default's). The face
formulation (3.2.7) runs on the same worlds both ways: by cuts (the default) and as the thesis'
SOS MISOCP.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
from tqdm import tqdm

from bench.report import RESULTS, median, print_table, speed_probe, write_json
from contactmip.uav import PlannerOptions, plan, plan_faces, scenes, smooth
from contactmip.uav.errors import InfeasiblePlanError, UAVError

# seconds, Mosek on 2014-15 hardware (thesis Figs. 3-4 to 3-7, 3.2.5; reference-facts 3)
PUBLISHED = {"simple-1": 0.1, "simple-3": 1.3, "simple-5": 4.0, "random-5-7": 14.1,
             "random-5-faces": 27.5, "clusters": 20.0, "forest": 200.0, "office": 200.0,
             "smooth": 1.5}


def run_regions(scene, degree, time_limit, method="cuts", continuity=None):
    regions = scene.regions or scene.grow_regions()
    opts = PlannerOptions(degree=degree, pieces=scene.pieces, radius=scene.radius,
                          time_limit=time_limit, method=method, continuity=continuity)
    try:
        res = plan(regions, scene.boundary, opts)
    except (UAVError, InfeasiblePlanError) as err:
        return None, {"solved": False, "time": None, "objective": None, "error": type(err).__name__}
    return res, {"solved": res.status == "optimal", "time": res.time, "objective": res.objective,
                 "gap": res.gap, "nodes": res.nodes, "verified": bool(res.verify().ok),
                 "iris_time": scene.iris_time}


def run_faces(scene, time_limit, method="cuts"):
    opts = PlannerOptions(degree=3, pieces=scene.pieces, radius=scene.radius, time_limit=time_limit,
                          method=method)
    try:
        res = plan_faces(scene.obstacles, scene.lower, scene.upper, scene.boundary, opts)
    except (UAVError, InfeasiblePlanError) as err:
        return {"solved": False, "time": None, "objective": None, "error": type(err).__name__}
    return {"solved": res.status == "optimal", "time": res.time, "objective": res.objective,
            "gap": res.gap, "nodes": res.nodes,
            "verified": bool(res.verify().ok) if res.trajectory is not None else False}


class Runs:
    """Checkpoint: one JSON line per finished run, so an interrupted benchmark can resume."""

    def __init__(self, resume: bool):
        self.path = RESULTS / "uav-runs.jsonl"
        RESULTS.mkdir(exist_ok=True)
        self.done = {}
        if resume and self.path.exists():
            for line in self.path.read_text().splitlines():
                row = json.loads(line)
                self.done[row["key"]] = row
        elif self.path.exists():
            self.path.unlink()

    def get(self, key, fn):
        if key not in self.done:
            row = {"key": key, **fn()}
            with self.path.open("a") as fh:
                fh.write(json.dumps(row) + "\n")
            self.done[key] = row
        return self.done[key]


def fig36(runs: Runs, counts, region_counts, worlds, time_limit, seed):
    rows = []
    jobs = [(k, w) for k in counts for w in range(worlds)]
    for k, w in tqdm(jobs, desc="Fig. 3-6 worlds", leave=False):
        world_seed = seed * 1000 + 10 * k + w
        for R in region_counts:
            def job():
                scene = scenes.random_world(np.random.default_rng(world_seed), k, R)
                scene.grow_regions()
                return run_regions(scene, 3, time_limit)[1]
            rows.append({"setting": f"{R} regions", "obstacles": k, "world": w,
                         **runs.get(f"fig36-{k}-{R}-{w}-{seed}", job)})

        def job_sos():
            scene = scenes.random_world(np.random.default_rng(world_seed), k, 7)
            scene.grow_regions()
            return run_regions(scene, 3, time_limit, "sos")[1]
        rows.append({"setting": "7 regions, SOS MISOCP", "obstacles": k, "world": w,
                     **runs.get(f"fig36-{k}-7sos-{w}-{seed}", job_sos)})

        for method, setting in (("cuts", "faces"), ("sos", "faces, SOS MISOCP")):
            def job_faces(method=method):
                return run_faces(scenes.random_world(np.random.default_rng(world_seed), k, 5),
                                 time_limit, method)
            rows.append({"setting": setting, "obstacles": k, "world": w,
                         **runs.get(f"fig36-{k}-faces-{method}-{w}-{seed}", job_faces)})
    return rows


def summarise_fig36(rows):
    table = []
    for s in sorted({r["setting"] for r in rows}, key=lambda s: (s.startswith("faces"), s)):
        for k in sorted({r["obstacles"] for r in rows}):
            g = [r for r in rows if r["setting"] == s and r["obstacles"] == k]
            solved = [r for r in g if r["solved"]]
            table.append({"setting": s, "obstacles": k, "worlds": len(g),
                          "solved": len(solved) / max(1, len(g)),
                          "median_s": median([r["time"] for r in solved]),
                          "mean_s": float(np.mean([r["time"] for r in solved])) if solved else None,
                          "max_s": max((r["time"] for r in solved), default=None),
                          "mean_cost": float(np.mean([r["objective"] for r in solved])) if solved else None,
                          "verified": all(r.get("verified", False) for r in solved)})
    return table


def median_of(fn, k: int = 11, below: float = 1.0) -> dict:
    """``fn``'s row, with the median time of ``k`` calls when the first takes under ``below``
    seconds (a single call of a few milliseconds measures mostly the machine's noise; this
    machine's speed moves by up to 1.5x within seconds, so 11 rather than 5)."""
    row = fn()
    if row.get("time") is not None and row["time"] < below:
        times = [row["time"]] + [fn()["time"] for _ in range(k - 1)]
        row = {**row, "time": median(times), "times": times}
    return row


def single_scenes(runs: Runs, quick: bool, time_limit: float, seed: int):
    rows = []

    def add(name, key_pub, fn, sos=None):
        """One scene's row; ``sos``: the same plan by the thesis' SOS MISOCP, in the same run."""
        row = runs.get(f"scene-{name}-{seed}", lambda: median_of(fn))
        pub = PUBLISHED[key_pub]
        out = {"scene": name, "published_s": pub, **{k: row.get(k) for k in
               ("solved", "time", "objective", "gap", "nodes", "verified", "iris_time")},
               "speedup": pub / row["time"] if row.get("time") else None}
        if sos is not None:
            ref = runs.get(f"scene-{name}-sos-{seed}", lambda: median_of(sos))
            out.update(sos_s=ref.get("time"), sos_objective=ref.get("objective"),
                       sos_over_cuts=ref["time"] / row["time"] if ref.get("time") and
                       row.get("time") else None)
        rows.append(out)

    simple = scenes.simple()
    simple.grow_regions()
    run_regions(simple, 1, time_limit)  # untimed: loads the compiled kernels (~0.2 s, once per process)
    add("simple deg 1", "simple-1", lambda: run_regions(simple, 1, time_limit)[1])
    cache = {}

    def deg3():
        res, row = run_regions(simple, 3, time_limit)
        cache["res"] = res
        return row
    add("simple deg 3", "simple-3", deg3, lambda: run_regions(simple, 3, time_limit, "sos")[1])

    def deg5():
        res = cache.get("res") or run_regions(simple, 3, time_limit)[0]
        t0 = time.perf_counter()
        s = smooth(res)
        return {"solved": True, "time": time.perf_counter() - t0, "objective": s.objective,
                "verified": bool(s.verify().ok)}
    add("simple deg 5 (re-solve)", "smooth", deg5)
    # degree 5 planned as one mixed-integer problem (the thesis' Fig. 3-4 deg 5), which only the
    # cuts can take (the SOS model needs 3x3 Grams); C3 as the re-solve (C2 admits zero snap)
    add("simple deg 5 (mixed-integer)", "simple-5",
        lambda: run_regions(simple, 5, time_limit, continuity=3)[1])
    r57 = scenes.random_world(np.random.default_rng(seed * 1000 + 55), 5, 7)
    r57.grow_regions()
    add("random 5 obst, 7 regions", "random-5-7", lambda: run_regions(r57, 3, time_limit)[1],
        lambda: run_regions(r57, 3, time_limit, "sos")[1])
    add("random 5 obst, faces", "random-5-faces", lambda: run_faces(r57, time_limit),
        lambda: run_faces(r57, time_limit, "sos"))
    if quick:
        return rows
    rng = np.random.default_rng(seed)
    for name, make in (("clusters", lambda: scenes.clusters(rng)),
                       ("forest", lambda: scenes.forest()), ("office", lambda: scenes.office())):
        sc = make()
        sc.grow_regions()
        add(name, name, lambda sc=sc: run_regions(sc, 3, time_limit)[1],
            lambda sc=sc: run_regions(sc, 3, time_limit, "sos")[1])
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.uav", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, default=None, help="seconds per solve")
    args = p.parse_args(argv)
    quick = args.quick
    time_limit = args.time_limit or (30.0 if quick else 300.0)
    runs = Runs(args.resume)
    t0 = time.perf_counter()
    probe = [speed_probe()]
    scene_rows = single_scenes(runs, quick, time_limit, args.seed)
    probe.append(speed_probe())
    print_table(scene_rows, ["scene", "solved", "time", "published_s", "speedup", "sos_s",
                             "sos_over_cuts", "objective", "sos_objective", "gap", "nodes",
                             "verified"],
                "Single scenes: time to a proven 1 % gap (s) vs the published Mosek times")
    print(f"speed probe (bench.report.speed_probe, to read the times against the machine's "
          f"spell): {probe[0]:.3f} s before the scenes, {probe[1]:.3f} s after")
    rows = fig36(runs, (2, 4) if quick else (2, 4, 6), (5, 7, 9), 2 if quick else 20,
                 time_limit, args.seed)
    table = summarise_fig36(rows)
    print_table(table, ["setting", "obstacles", "worlds", "solved", "median_s", "mean_s", "max_s",
                        "mean_cost", "verified"],
                f"Fig. 3-6: random worlds, 6 degree-3 pieces (cap {time_limit:g} s per solve)")
    from contactmip.viz.uav import plot_benchmark
    png = plot_benchmark(RESULTS / "uav-fig3-6.png", rows)
    path = write_json("uav", {"quick": quick, "time_limit": time_limit, "seed": args.seed,
                              "scenes": scene_rows, "speed_probe_s": probe, "fig36": table,
                              "runs": rows,
                              "total_time": time.perf_counter() - t0})
    print(f"\nwrote {path} and {png} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
