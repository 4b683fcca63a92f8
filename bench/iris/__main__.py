"""IRIS benchmark: contactmip.geometry.iris vs Drake's Iris on the same worlds and seeds.

    python -m bench.iris [--quick] [--seed S] [--out bench/results/iris.json]

Worlds: random axis-aligned boxes in [0, 10]^d (2-D: 10, 100, 500, 3000; 3-D: 50, 500) and
iris-distro's WAFR-2014 cubes (half-width N^(-1/d), seed at the centre). Both tools get the
same obstacles (vertex lists; Drake as VPolytope), seed and box domain, each with its default
options. Reported per case: median time per region (world generation and obstacle conversion
excluded, measured separately), Drake/contactmip time ratio, median region volume ratio
(contactmip / Drake) and the number of (region, obstacle) pairs whose interiors intersect,
found by an exact LP (scipy HiGHS) that neither tool's own test shares. Drake runs twice per
region: with its defaults, and with our stopping rule and start ball ("drake=" columns), so the
time ratio is not decided by the rules alone (the rules are printed in the header).

Every case runs on two sets of worlds: "tuned" (from ``--seed``) and "held-out" (as many,
from a fresh seed printed at the start and written to the JSON; ``--heldout-seed S``
reproduces a run).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import platform
import sys
import time
from types import SimpleNamespace

import numpy as np
from scipy.optimize import linprog
from tqdm import tqdm

from bench.report import HELDOUT, TUNED, add_heldout_arg, heldout_rng, heldout_seed
from contactmip.geometry import IrisOptions, Polytope, iris
from contactmip.geometry.worlds import free_points, random_boxes, wafr

CASES = [("random", 2, 10), ("random", 2, 100), ("random", 2, 500), ("random", 2, 3000),
         ("random", 3, 50), ("random", 3, 500), ("wafr", 2, 100), ("wafr", 2, 1000),
         ("wafr", 3, 100), ("wafr", 3, 1000)]


DRAKE_START_RADIUS = 1e-2   # Drake's Iris (geometry/optimization/iris.cc, kEpsilonEllipsoid)
# Drake's IrisOptions defaults (geometry/optimization/iris.h), printed when Drake is absent
DRAKE_DEFAULTS = {"termination_threshold": 2e-2, "relative_termination_threshold": 1e-3,
                  "iteration_limit": 100}


def load_drake():
    try:
        from pydrake.geometry.optimization import (HPolyhedron, Hyperellipsoid, Iris,
                                                   IrisOptions as DrakeOptions, VPolytope)
    except ImportError:
        return None
    from importlib.metadata import PackageNotFoundError, version
    try:
        v = version("drake")
    except PackageNotFoundError:
        v = "?"
    return dict(HPolyhedron=HPolyhedron, Hyperellipsoid=Hyperellipsoid, Iris=Iris,
                IrisOptions=DrakeOptions, VPolytope=VPolytope, version=v)


def stopping_rules(drake) -> dict:
    """The stopping rules compared, read from the two option objects' defaults (Drake's
    documented ones when it is not installed)."""
    ours = IrisOptions()
    rules = {"ours": f"stop when the ellipsoid's volume grows by less than "
                     f"{ours.termination_threshold:g} of its previous volume (relative), or "
                     f"after {ours.iteration_limit} iterations; start ball radius "
                     f"{ours.initial_radius:g} (iris-distro's rule)"}
    d = drake["IrisOptions"]() if drake else SimpleNamespace(**DRAKE_DEFAULTS)
    rules["drake"] = (("" if drake else "(not installed, not run) ") +
                      f"Drake Iris defaults: stop when the volume grows by at most "
                      f"{d.termination_threshold:g} (absolute, in length^d) or by at most "
                      f"{d.relative_termination_threshold:g} of the previous best volume "
                      f"(relative), or after {d.iteration_limit} iterations; start ball "
                      f"radius {DRAKE_START_RADIUS:g}")
    if drake:
        rules["drake="] = (f"Drake with our rule: absolute test off, relative "
                           f"{ours.termination_threshold:g}, {ours.iteration_limit} iterations, "
                           f"start ball radius {ours.initial_radius:g}")
    return rules


def intersections(region: Polytope, obstacles: list[np.ndarray], tol: float = 1e-6
                  ) -> tuple[int, float]:
    """(count, deepest) of obstacles with a point inside the region by more than tol: depth =
    max t s.t. A x + t <= b, x in conv(V) (LP); boxes disjoint from the region's bounding box
    are skipped, which is exact."""
    V = region.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    count, deepest = 0, 0.0
    for W in obstacles:
        if np.any(W.max(axis=0) < lo - tol) or np.any(W.min(axis=0) > hi + tol):
            continue
        k = W.shape[0]
        res = linprog(np.r_[np.zeros(k), -1.0],
                      A_ub=np.hstack([region.A @ W.T, np.ones((region.n_faces, 1))]),
                      b_ub=region.b, A_eq=np.r_[np.ones(k), 0.0][None], b_eq=[1.0],
                      bounds=[(0, None)] * k + [(None, None)], method="highs")
        if res.status == 0 and -res.fun > tol:
            count, deepest = count + 1, max(deepest, -res.fun)
    return count, deepest


def drake_region(drake, obstacles_d, seed, lower, upper, matched: bool
                 ) -> tuple[Polytope, float]:
    """Drake's region with its default options, or (``matched``) with our stopping rule."""
    domain = drake["HPolyhedron"].MakeBox(lower, upper)
    options = drake["IrisOptions"]()
    if matched:
        ours = IrisOptions()
        options.termination_threshold = -1.0
        options.relative_termination_threshold = ours.termination_threshold
        options.iteration_limit = ours.iteration_limit
        options.starting_ellipse = drake["Hyperellipsoid"].MakeHypersphere(ours.initial_radius,
                                                                          seed)
    t = time.perf_counter()
    H = drake["Iris"](obstacles_d, seed, domain, options)
    elapsed = time.perf_counter() - t
    return Polytope(H.A(), H.b()), elapsed


def run_case(kind, dim, n, worlds, seeds_per_world, rng, drake, progress):
    rows = []
    for _ in range(worlds):
        world = random_boxes(rng, n, dim) if kind == "random" else wafr(rng, n, dim)
        t = time.perf_counter()
        obs = world.obstacle_set()
        prep = time.perf_counter() - t
        seeds = (world.seeds if kind == "wafr" else free_points(world, obs, rng, seeds_per_world))
        obstacles_d = None
        prep_d = float("nan")
        if drake:
            t = time.perf_counter()
            obstacles_d = [drake["VPolytope"](np.ascontiguousarray(V.T)) for V in world.obstacles]
            prep_d = time.perf_counter() - t
        for seed in seeds:
            t = time.perf_counter()
            ours = iris(obs, seed, world.bounds)
            t_ours = time.perf_counter() - t
            row = dict(time=t_ours, volume=ours.region.volume, iterations=len(ours.history),
                       faces=ours.region.n_faces, prep=prep, prep_drake=prep_d,
                       hits=intersections(ours.region, world.obstacles))
            row["hits"], row["depth"] = row["hits"]
            if drake:
                region_d, t_d = drake_region(drake, obstacles_d, seed, world.lower, world.upper,
                                             False)
                row.update(time_drake=t_d, volume_drake=region_d.volume,
                           faces_drake=region_d.n_faces,
                           hits_drake=intersections(region_d, world.obstacles))
                row["hits_drake"], row["depth_drake"] = row["hits_drake"]
                region_m, t_m = drake_region(drake, obstacles_d, seed, world.lower, world.upper,
                                             True)
                row.update(time_matched=t_m, volume_matched=region_m.volume,
                           hits_matched=intersections(region_m, world.obstacles)[0])
            rows.append(row)
            progress.update(1)
    return rows


def summarise(part, kind, dim, n, rows, drake) -> dict:
    med = lambda key: float(np.median([r[key] for r in rows]))  # noqa: E731
    out = dict(set=part, world=kind, dim=dim, obstacles=n, regions=len(rows),
               median_ms=1e3 * med("time"), median_iterations=med("iterations"),
               prep_ms=1e3 * med("prep"), intersections=int(sum(r["hits"] for r in rows)),
               deepest_intersection=float(max(r["depth"] for r in rows)))
    if drake:
        out.update(drake_median_ms=1e3 * med("time_drake"),
                   drake_prep_ms=1e3 * med("prep_drake"),
                   time_ratio=med("time_drake") / med("time"),
                   volume_ratio_median=float(np.median([r["volume"] / r["volume_drake"]
                                                        for r in rows])),
                   volume_ratio_min=float(min(r["volume"] / r["volume_drake"] for r in rows)),
                   drake_intersections=int(sum(r["hits_drake"] for r in rows)),
                   drake_deepest_intersection=float(max(r["depth_drake"] for r in rows)),
                   matched_median_ms=1e3 * med("time_matched"),
                   matched_time_ratio=med("time_matched") / med("time"),
                   matched_volume_ratio_median=float(np.median(
                       [r["volume"] / r["volume_matched"] for r in rows])),
                   matched_intersections=int(sum(r["hits_matched"] for r in rows)))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.iris", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true",
                   help="2 worlds x 2 seeds per case and set (~4 min)")
    p.add_argument("--seed", type=int, default=0, help="seed of the tuned worlds")
    add_heldout_arg(p)
    p.add_argument("--out", type=Path, default=Path("bench/results/iris.json"))
    args = p.parse_args(argv)
    held = heldout_seed(args.heldout_seed)
    drake = load_drake()
    if drake is None:
        print("Drake not installed (no pydrake): measuring contactmip alone "
              "(pip install drake for the comparison)", flush=True)
    rules = stopping_rules(drake)
    worlds, seeds = (2, 2) if args.quick else (5, 3)
    rngs = {TUNED: np.random.default_rng(args.seed), HELDOUT: heldout_rng(held)}
    total = 2 * sum(worlds * (1 if k == "wafr" else seeds) for k, _, _ in CASES)
    results = []
    with tqdm(total=total, desc="regions", file=sys.stderr) as bar:
        for kind, dim, n in CASES:
            for part, rng in rngs.items():
                rows = run_case(kind, dim, n, worlds, seeds, rng, drake, bar)
                results.append(summarise(part, kind, dim, n, rows, drake))
    print(f"Drake {drake['version']}" if drake else "Drake not installed")
    for name, rule in rules.items():
        print(f"stopping rule {name}: {rule}")
    print(f"tuned worlds: --seed {args.seed}; held-out worlds: seed {held}")
    header = f"{'set':8} {'world':8} {'d':>2} {'N':>5} {'reg':>4} {'ours ms':>8} {'iters':>5}"
    if drake:
        header += (f" {'drake ms':>9} {'speedup':>8} {'vol med':>8} {'vol min':>8} {'hits':>5}"
                   f" {'d hits':>6} {'d depth':>8} {'drake= ms':>9} {'speedup=':>8} {'vol= med':>8}"
                   f" {'=hits':>5}")
    else:
        header += f" {'hits':>5}"
    print(header)
    for r in results:
        line = (f"{r['set']:8} {r['world']:8} {r['dim']:>2} {r['obstacles']:>5} {r['regions']:>4} "
                f"{r['median_ms']:>8.1f} {r['median_iterations']:>5.0f}")
        if drake:
            line += (f" {r['drake_median_ms']:>9.1f} {r['time_ratio']:>7.1f}x "
                     f"{r['volume_ratio_median']:>8.3f} {r['volume_ratio_min']:>8.3f} "
                     f"{r['intersections']:>5} {r['drake_intersections']:>6} "
                     f"{r['drake_deepest_intersection']:>8.1e} {r['matched_median_ms']:>9.1f} "
                     f"{r['matched_time_ratio']:>7.1f}x {r['matched_volume_ratio_median']:>8.3f} "
                     f"{r['matched_intersections']:>5}")
        else:
            line += f" {r['intersections']:>5}"
        print(line)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(dict(
        quick=args.quick, seed=args.seed, heldout_seed=held,
        drake=drake["version"] if drake else None, stopping_rules=rules,
        python=platform.python_version(), machine=platform.machine(), cases=results), indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
