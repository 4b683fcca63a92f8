"""`contactmip iris`: grow IRIS regions in a generated world or the user's FILE.json.

FILE.json: {"lower": [...], "upper": [...], "obstacles": [[[x, y, ...], ...], ...],
            "seeds": [[x, y, ...], ...]}   (seeds optional; automatic seeding fills up to K)
Writes DIR/regions.png and DIR/regions.json:
    {"regions": [{"A": [[...]], "b": [...], "volume": v,
                  "ellipsoid": {"C": [[...]], "d": [...]}, "seed": [...]}, ...]}
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import numpy as np

from .errors import GeometryError
from .iris import IrisOptions
from .seeding import SeedingOptions, auto_seed
from .worlds import World, random_boxes, wafr


def register(subparsers) -> None:
    p = subparsers.add_parser("iris", help="large obstacle-free convex regions (IRIS)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", default="random2d",
                   help="random2d | random3d | wafr | FILE.json (default random2d)")
    p.add_argument("--obstacles", type=int, default=30, help="obstacles in a generated world")
    p.add_argument("--seed", type=int, default=0, help="random seed of a generated world")
    p.add_argument("--regions", type=int, default=4, help="regions K (given seeds first)")
    p.add_argument("--grid", type=int, default=20, help="seeding grid points per axis")
    p.add_argument("--margin", type=float, default=0.0, help="clearance from every obstacle")
    p.add_argument("--out", type=Path, default=Path("out/iris"), help="output directory")
    p.set_defaults(func=run)


def make_world(args) -> World:
    rng = np.random.default_rng(args.seed)
    if args.world == "random2d":
        return random_boxes(rng, args.obstacles, 2)
    if args.world == "random3d":
        return random_boxes(rng, args.obstacles, 3)
    if args.world == "wafr":
        return wafr(rng, args.obstacles, 2)
    return World.from_json(Path(args.world))


def regions_json(steps) -> dict:
    return {"regions": [{"A": s.result.region.A.tolist(), "b": s.result.region.b.tolist(),
                         "volume": s.result.region.volume,
                         "ellipsoid": {"C": s.result.ellipsoid.C.tolist(),
                                       "d": s.result.ellipsoid.d.tolist()},
                         "seed": np.asarray(s.seed).tolist()} for s in steps]}


def run(args) -> int:
    from ..viz.iris import plot_regions, plot_seeding
    try:
        world = make_world(args)
        obs = world.obstacle_set()
        result = auto_seed(obs, world.bounds, SeedingOptions(args.regions, args.grid),
                           IrisOptions(margin=args.margin), seeds=world.seeds)
    except GeometryError as exc:
        print(f"contactmip iris: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    steps = result.steps
    for s in steps:
        if not s.result.verify(obs, args.margin):
            print(f"contactmip iris: region at seed {s.seed} failed verification", file=sys.stderr)
            return 1
    (args.out / "regions.json").write_text(json.dumps(regions_json(steps), indent=1))
    plot_regions(args.out / "regions.png", world.obstacles, [s.result.region for s in steps],
                 [s.result.ellipsoid for s in steps], [s.seed for s in steps], world.bounds,
                 f"{len(steps)} IRIS regions, {len(world.obstacles)} obstacles")
    if world.dim == 2:
        plot_seeding(args.out / "seeding.png", result, world.obstacles, world.bounds)
    for k, s in enumerate(steps):
        print(f"region {k + 1}: seed {np.round(s.seed, 3).tolist()}  faces "
              f"{s.result.region.n_faces}  volume {s.result.region.volume:.4g}  iterations "
              f"{len(s.result.history)}  verified")
    print(f"wrote {args.out / 'regions.json'} and {args.out / 'regions.png'}")
    return 0
