"""UAV planner benchmark (thesis 3.3): the Fig. 3-6 protocol and the single scenes.

    python -m bench.uav            # Fig. 3-6: 20 worlds per bar; all scenes
    python -m bench.uav --quick    # a few minutes: 2 worlds per bar, 2 and 4 obstacles,
                                   # the Fig. 3-4 world in degrees 1, 3, 5, the Fig. 3-5 world
    python -m bench.uav --resume   # skip runs already in bench/results/uav-runs.jsonl
                                   # (and keep the held-out seed it started with)

Every mixed-integer solve is to a proven 1 % gap (the original's), capped by --time-limit; a
world counts as solved when the gap is proven (a world whose regions do not join start and
goal counts as unsolved, as in the thesis). Times are whole planner calls (build, solve,
polish); IRIS is timed separately; a single-scene time under 1 s is the median of 11 calls.
Region rows use the planner's default, sampled-time cuts
(``contactmip.uav.cuts``); the thesis' SOS MISOCP (``method="sos"``) plans the same scenes and
the 7-region worlds in the same run (``sos_over_cuts``: its time over the default's). The face
formulation (3.2.7) runs on the same worlds both ways: by cuts (the default) and as the thesis'
SOS MISOCP.

Held-out part: the single scenes are fixed thesis figures, so beside them run scenes of the same
kinds drawn from a fresh seed (printed, written to the JSON; ``--heldout-seed S`` reproduces a
run): a Fig. 3-5 world (5 obstacles, 7 regions, both formulations) and random 3-D forests
(``scenes.forest(rng)``: the six trunks jittered), and the Fig. 3-6 protocol on as many
held-out worlds as tuned ones.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
from tqdm import tqdm

from bench.report import (HELDOUT, TUNED, RESULTS, add_heldout_arg, heldout_rng, heldout_seed, median,
                          print_table, speed_probe, write_json)
from contactmip.errors import ContactMipError
from contactmip.uav import PlannerOptions, plan, plan_faces, scenes, smooth

# seconds, Mosek on 2014-15 hardware (thesis Figs. 3-4 to 3-7, 3.2.5, 3.3.1)
PUBLISHED = {"simple-1": 0.1, "simple-3": 1.3, "simple-5": 4.0, "random-5-7": 14.1,
             "random-5-faces": 27.5, "clusters": 20.0, "forest": 200.0, "office": 200.0,
             "smooth": 1.5}


def failed(err: ContactMipError) -> dict:
    """The row of a run that failed with a typed error (IRIS, planning or verification)."""
    return {"solved": False, "time": None, "objective": None,
            "error": f"{type(err).__name__}: {err}"[:160]}


def run_regions(scene, degree, time_limit, method="cuts", continuity=None):
    """The scene's regions (grown on first use) planned; a typed failure is a row."""
    opts = PlannerOptions(degree=degree, pieces=scene.pieces, radius=scene.radius,
                          time_limit=time_limit, method=method, continuity=continuity)
    try:
        regions = scene.regions or scene.grow_regions()
        res = plan(regions, scene.boundary, opts)
    except ContactMipError as err:
        return None, failed(err)
    return res, {"solved": res.status == "optimal", "time": res.time, "objective": res.objective,
                 "gap": res.gap, "nodes": res.nodes,
                 "verified": bool(res.verify().ok) if res.trajectory is not None else False,
                 "iris_time": scene.iris_time}


def run_faces(scene, time_limit, method="cuts"):
    opts = PlannerOptions(degree=3, pieces=scene.pieces, radius=scene.radius, time_limit=time_limit,
                          method=method)
    try:
        res = plan_faces(scene.obstacles, scene.lower, scene.upper, scene.boundary, opts)
    except ContactMipError as err:
        return failed(err)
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


def fig36(runs: Runs, counts, region_counts, worlds, time_limit, part, tag, world_seed):
    """The Fig. 3-6 protocol on ``worlds`` worlds per obstacle count; ``world_seed(k, w)``
    seeds world w of k obstacles, ``tag`` names the set in the checkpoint's keys."""
    rows = []
    jobs = [(k, w) for k in counts for w in range(worlds)]
    for k, w in tqdm(jobs, desc=f"Fig. 3-6 worlds ({part})", leave=False):
        def world(R, k=k, w=w):
            return scenes.random_world(np.random.default_rng(world_seed(k, w)), k, R)
        for R in region_counts:
            rows.append({"setting": f"{R} regions", "set": part, "obstacles": k, "world": w,
                         **runs.get(f"fig36-{k}-{R}-{w}-{tag}",
                                    lambda R=R: run_regions(world(R), 3, time_limit)[1])})
        rows.append({"setting": "7 regions, SOS MISOCP", "set": part, "obstacles": k, "world": w,
                     **runs.get(f"fig36-{k}-7sos-{w}-{tag}",
                                lambda: run_regions(world(7), 3, time_limit, "sos")[1])})
        for method, setting in (("cuts", "faces"), ("sos", "faces, SOS MISOCP")):
            rows.append({"setting": setting, "set": part, "obstacles": k, "world": w,
                         **runs.get(f"fig36-{k}-faces-{method}-{w}-{tag}",
                                    lambda method=method: run_faces(world(5), time_limit, method))})
    return rows


def summarise_fig36(rows):
    table = []
    for s in sorted({r["setting"] for r in rows}, key=lambda s: (s.startswith("faces"), s)):
        for k in sorted({r["obstacles"] for r in rows}):
            for part in (TUNED, HELDOUT):
                g = [r for r in rows if r["setting"] == s and r["obstacles"] == k
                     and r["set"] == part]
                if not g:
                    continue
                solved = [r for r in g if r["solved"]]
                table.append({
                    "setting": s, "set": part, "obstacles": k, "worlds": len(g),
                    "solved": len(solved) / len(g),
                    "median_s": median([r["time"] for r in solved]),
                    "mean_s": float(np.mean([r["time"] for r in solved])) if solved else None,
                    "max_s": max((r["time"] for r in solved), default=None),
                    "mean_cost": float(np.mean([r["objective"] for r in solved])) if solved else None,
                    "verified": all(r.get("verified", False) for r in solved),
                    "errors": sum("error" in r for r in g)})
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


def single_scenes(runs: Runs, quick: bool, time_limit: float, seed: int, held: int):
    """The thesis' single scenes (tuned: the scenes the presets were measured on) and, beside
    them, held-out scenes of the same kinds: a Fig. 3-5 world and random 3-D forests (trunks
    jittered by ``scenes.forest(rng)``) from the held-out seed."""
    rows = []

    def add(name, key_pub, fn, sos=None, part=TUNED, key=None):
        """One scene's row; ``sos``: the same plan by the thesis' SOS MISOCP, in the same run."""
        key = key or f"scene-{name}-{seed}"
        row = runs.get(key, lambda: median_of(fn))
        pub = PUBLISHED[key_pub]
        out = {"scene": name, "set": part, "published_s": pub,
               **{k: row.get(k) for k in ("solved", "time", "objective", "gap", "nodes",
                                          "verified", "iris_time", "error")},
               "speedup": pub / row["time"] if row.get("time") else None}
        if sos is not None:
            ref = runs.get(f"{key}-sos", lambda: median_of(sos))
            out.update(sos_s=ref.get("time"), sos_objective=ref.get("objective"),
                       sos_over_cuts=ref["time"] / row["time"] if ref.get("time") and
                       row.get("time") else None)
        rows.append(out)

    simple = scenes.simple()
    run_regions(simple, 1, time_limit)  # untimed: grows the regions and loads the compiled kernels
    add("simple deg 1", "simple-1", lambda: run_regions(simple, 1, time_limit)[1])
    cache = {}

    def deg3():
        res, row = run_regions(simple, 3, time_limit)
        cache["res"] = res
        return row
    add("simple deg 3", "simple-3", deg3, lambda: run_regions(simple, 3, time_limit, "sos")[1])

    def deg5():
        res = cache.get("res") or run_regions(simple, 3, time_limit)[0]
        if res is None or res.trajectory is None:
            return {"solved": False, "time": None, "objective": None,
                    "error": "no degree-3 plan to re-solve"}
        t0 = time.perf_counter()
        try:
            s = smooth(res)
        except ContactMipError as err:
            return failed(err)
        return {"solved": True, "time": time.perf_counter() - t0, "objective": s.objective,
                "verified": bool(s.verify().ok)}
    add("simple deg 5 (re-solve)", "smooth", deg5)
    # degree 5 planned as one mixed-integer problem (the thesis' Fig. 3-4 deg 5), which only the
    # cuts can take (the SOS model needs 3x3 Grams); C3 as the re-solve (C2 admits zero snap)
    add("simple deg 5 (mixed-integer)", "simple-5",
        lambda: run_regions(simple, 5, time_limit, continuity=3)[1])
    worlds = {TUNED: (scenes.random_world(np.random.default_rng(seed * 1000 + 55), 5, 7), ""),
              HELDOUT: (scenes.random_world(heldout_rng(held, 55), 5, 7), f" (h{held})")}
    for part, (r57, suffix) in worlds.items():
        tag = seed if part == TUNED else f"h{held}"
        add(f"random 5 obst, 7 regions{suffix}", "random-5-7",
            lambda r57=r57: run_regions(r57, 3, time_limit)[1],
            lambda r57=r57: run_regions(r57, 3, time_limit, "sos")[1], part,
            f"scene-random 5 obst, 7 regions-{tag}")
        add(f"random 5 obst, faces{suffix}", "random-5-faces",
            lambda r57=r57: run_faces(r57, time_limit),
            lambda r57=r57: run_faces(r57, time_limit, "sos"), part,
            f"scene-random 5 obst, faces-{tag}")
    named = [("forest", scenes.forest)] if quick else [
        ("clusters", lambda: scenes.clusters(np.random.default_rng(seed))),
        ("forest", scenes.forest), ("office", scenes.office)]
    for name, make in named:
        sc = make()
        add(name, name, lambda sc=sc: run_regions(sc, 3, time_limit)[1],
            lambda sc=sc: run_regions(sc, 3, time_limit, "sos")[1])
    for i in range(1 if quick else 3):
        sc = scenes.forest(heldout_rng(held, 3, i))
        add(f"forest h{i} (h{held})", "forest", lambda sc=sc: run_regions(sc, 3, time_limit)[1],
            lambda sc=sc: run_regions(sc, 3, time_limit, "sos")[1], HELDOUT,
            f"scene-forest-h{i}-h{held}")
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.uav", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--seed", type=int, default=0, help="seed of the tuned worlds")
    add_heldout_arg(p)
    p.add_argument("--time-limit", type=float, default=None, help="seconds per solve")
    args = p.parse_args(argv)
    quick = args.quick
    time_limit = args.time_limit or (30.0 if quick else 300.0)
    runs = Runs(args.resume)
    # a resumed run keeps the held-out seed its checkpoint was started with
    given = args.heldout_seed
    if given is None and "heldout-seed" in runs.done:
        given = runs.done["heldout-seed"]["seed"]
    held = heldout_seed(given)
    if runs.get("heldout-seed", lambda: {"seed": held})["seed"] != held:
        p.error(f"--resume: the checkpoint's held-out seed is "
                f"{runs.done['heldout-seed']['seed']}, not {held}")
    t0 = time.perf_counter()
    probe = [speed_probe()]
    scene_rows = single_scenes(runs, quick, time_limit, args.seed, held)
    probe.append(speed_probe())
    shown = [{**r, "error": r["error"][:48]} if r.get("error") else r for r in scene_rows]
    print_table(shown, ["scene", "set", "solved", "time", "published_s", "speedup", "sos_s",
                             "sos_over_cuts", "objective", "sos_objective", "gap", "nodes",
                             "verified", "error"],
                f"Single scenes: time to a proven 1 % gap (s) vs the published Mosek times "
                f"(held-out: seed {held})")
    print(f"speed probe (bench.report.speed_probe, to read the times against the machine's "
          f"spell): {probe[0]:.3f} s before the scenes, {probe[1]:.3f} s after")
    counts, worlds = ((2, 4), 2) if quick else ((2, 4, 6), 20)
    rows = (fig36(runs, counts, (5, 7, 9), worlds, time_limit, TUNED, args.seed,
                  lambda k, w: args.seed * 1000 + 10 * k + w)
            + fig36(runs, counts, (5, 7, 9), worlds, time_limit, HELDOUT, f"h{held}",
                    lambda k, w: [held, 20, 36, k, w]))
    table = summarise_fig36(rows)
    print_table(table, ["setting", "set", "obstacles", "worlds", "solved", "median_s", "mean_s",
                        "max_s", "mean_cost", "verified", "errors"],
                f"Fig. 3-6: random worlds, 6 degree-3 pieces (cap {time_limit:g} s per solve; "
                f"tuned: --seed {args.seed}, held-out: seed {held})")
    from contactmip.viz.uav import plot_benchmark
    png = plot_benchmark(RESULTS / "uav-fig3-6.png", [r for r in rows if r["set"] == TUNED])
    png_h = plot_benchmark(RESULTS / "uav-fig3-6-heldout.png",
                           [r for r in rows if r["set"] == HELDOUT])
    path = write_json("uav", {"quick": quick, "time_limit": time_limit, "seed": args.seed,
                              "heldout_seed": held, "scenes": scene_rows,
                              "speed_probe_s": probe, "fig36": table, "runs": rows,
                              "total_time": time.perf_counter() - t0})
    print(f"\nwrote {path}, {png} and {png_h} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
