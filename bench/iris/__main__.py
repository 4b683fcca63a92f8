"""IRIS benchmark: contactmip.geometry.iris vs Drake's Iris on the same worlds and seeds.

    python -m bench.iris [--quick] [--seed S] [--out bench/results/iris.json]

Worlds: random axis-aligned boxes in [0, 10]^d (2-D: 10, 100, 500, 3000; 3-D: 50, 500) and
iris-distro's WAFR-2014 cubes (half-width N^(-1/d), seed at the centre). Both tools get the
same obstacles (vertex lists; Drake as VPolytope), seed and box domain, each with its default
options. Reported per case: median time per region (world generation and obstacle conversion
excluded, measured separately), Drake/contactmip time ratio, median region volume ratio
(contactmip / Drake) and the number of (region, obstacle) pairs whose interiors intersect,
found by an exact LP (scipy HiGHS) that neither tool's own test shares.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import platform
import sys
import time

import numpy as np
from scipy.optimize import linprog
from tqdm import tqdm

from contactmip.geometry import Polytope, iris
from contactmip.geometry.worlds import free_points, random_boxes, wafr

CASES = [("random", 2, 10), ("random", 2, 100), ("random", 2, 500), ("random", 2, 3000),
         ("random", 3, 50), ("random", 3, 500), ("wafr", 2, 100), ("wafr", 2, 1000),
         ("wafr", 3, 100), ("wafr", 3, 1000)]


def load_drake():
    try:
        from pydrake.geometry.optimization import HPolyhedron, Iris, IrisOptions, VPolytope
        import pydrake
    except ImportError:
        return None
    return dict(HPolyhedron=HPolyhedron, Iris=Iris, IrisOptions=IrisOptions, VPolytope=VPolytope,
                version=getattr(pydrake, "__version__", "?"))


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


def drake_region(drake, obstacles_d, seed, lower, upper) -> tuple[Polytope, float]:
    domain = drake["HPolyhedron"].MakeBox(lower, upper)
    t = time.perf_counter()
    H = drake["Iris"](obstacles_d, seed, domain, drake["IrisOptions"]())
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
                region_d, t_d = drake_region(drake, obstacles_d, seed, world.lower, world.upper)
                row.update(time_drake=t_d, volume_drake=region_d.volume,
                           faces_drake=region_d.n_faces,
                           hits_drake=intersections(region_d, world.obstacles))
                row["hits_drake"], row["depth_drake"] = row["hits_drake"]
            rows.append(row)
            progress.update(1)
    return rows


def summarise(kind, dim, n, rows, drake) -> dict:
    med = lambda key: float(np.median([r[key] for r in rows]))
    out = dict(world=kind, dim=dim, obstacles=n, regions=len(rows),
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
                   drake_deepest_intersection=float(max(r["depth_drake"] for r in rows)))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.iris", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="2 worlds x 2 seeds per case (~2 min)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("bench/results/iris.json"))
    args = p.parse_args(argv)
    drake = load_drake()
    if drake is None:
        print("Drake (pydrake) is not installed: measuring contactmip alone "
              "(pip install drake for the comparison)", file=sys.stderr)
    worlds, seeds = (2, 2) if args.quick else (5, 3)
    rng = np.random.default_rng(args.seed)
    total = sum(worlds * (1 if k == "wafr" else seeds) for k, _, _ in CASES)
    results = []
    with tqdm(total=total, desc="regions", file=sys.stderr) as bar:
        for kind, dim, n in CASES:
            rows = run_case(kind, dim, n, worlds, seeds, rng, drake, bar)
            results.append(summarise(kind, dim, n, rows, drake))
    header = f"{'world':8} {'d':>2} {'N':>5} {'reg':>4} {'ours ms':>8} {'iters':>5}"
    if drake:
        header += (f" {'drake ms':>9} {'speedup':>8} {'vol med':>8} {'vol min':>8} {'hits':>5}"
                   f" {'d hits':>6} {'d depth':>8}")
    else:
        header += f" {'hits':>5}"
    print(header)
    for r in results:
        line = (f"{r['world']:8} {r['dim']:>2} {r['obstacles']:>5} {r['regions']:>4} "
                f"{r['median_ms']:>8.1f} {r['median_iterations']:>5.0f}")
        if drake:
            line += (f" {r['drake_median_ms']:>9.1f} {r['time_ratio']:>7.1f}x "
                     f"{r['volume_ratio_median']:>8.3f} {r['volume_ratio_min']:>8.3f} "
                     f"{r['intersections']:>5} {r['drake_intersections']:>6} "
                     f"{r['drake_deepest_intersection']:>8.1e}")
        else:
            line += f" {r['intersections']:>5}"
        print(line)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(dict(
        quick=args.quick, seed=args.seed, drake=drake["version"] if drake else None,
        python=platform.python_version(), machine=platform.machine(), cases=results), indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
