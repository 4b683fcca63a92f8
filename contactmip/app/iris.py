"""`contactmip iris`: grow IRIS regions in a generated world or the user's FILE.json.

FILE.json: {"lower": [...], "upper": [...], "obstacles": [[[x, y, ...], ...], ...],
            "seeds": [[x, y, ...], ...]}   (seeds optional; automatic seeding fills up to K)
Writes DIR/regions.json and, for a 2-D or 3-D world, DIR/regions.png:
    {"regions": [{"A": [[...]], "b": [...], "volume": v,
                  "ellipsoid": {"C": [[...]], "d": [...]}, "seed": [...]}, ...]}
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import numpy as np

from contactmip.errors import InputError
from contactmip.app.argtypes import bounded, nonnegative_float, nonnegative_int, writable_dir

from contactmip.geometry import IrisOptions, SeedingOptions, World, auto_seed, random_boxes, wafr

GENERATED = ("random2d", "random3d", "wafr")
MAX_OBSTACLES = 10_000       # a generated world; a user's file may hold more
MAX_REGIONS = 50           # each an IRIS run and a pass over the grid (50 in 3-D: minutes)
MAX_GRID = 1000              # per axis; the grid's total size is checked by the seeding
SEEDING_PANELS = 10          # the seeding figure has a panel per region


def register(subparsers) -> None:
    p = subparsers.add_parser("iris", help="large obstacle-free convex regions (IRIS)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", default="random2d",
                   help=f"{' | '.join(GENERATED)} | FILE.json (default random2d)")
    p.add_argument("--obstacles", type=bounded(int, 0, MAX_OBSTACLES), default=30,
                   help=f"obstacles in a generated world (0-{MAX_OBSTACLES})")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="random seed of a generated world")
    p.add_argument("--regions", type=bounded(int, 1, MAX_REGIONS), default=4,
                   help=f"regions K (given seeds first; 1-{MAX_REGIONS})")
    p.add_argument("--grid", type=bounded(int, 1, MAX_GRID), default=20,
                   help="seeding grid points per axis")
    p.add_argument("--margin", type=nonnegative_float, default=0.0,
                   help="clearance from every obstacle (>= 0)")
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
    path = Path(args.world)
    if not path.exists():
        raise InputError(f"--world {args.world!r} is neither one of {', '.join(GENERATED)} "
                         f"nor an existing file")
    return World.from_json(path)


def regions_json(steps) -> dict:
    return {"regions": [{"A": s.result.region.A.tolist(), "b": s.result.region.b.tolist(),
                         "volume": s.result.region.volume,
                         "ellipsoid": {"C": s.result.ellipsoid.C.tolist(),
                                       "d": s.result.ellipsoid.d.tolist()},
                         "seed": np.asarray(s.seed).tolist()} for s in steps]}


def run(args) -> int:
    from contactmip.viz.iris import plot_regions, plot_seeding
    out = writable_dir(args.out)
    world = make_world(args)
    obs = world.obstacle_set()
    result = auto_seed(obs, world.bounds, SeedingOptions(args.regions, args.grid),
                       IrisOptions(margin=args.margin), seeds=world.seeds)
    steps = result.steps
    if not steps:
        print("contactmip iris: no free grid point to seed a region; try a finer --grid",
              file=sys.stderr)
        return 1
    for s in steps:
        if not s.result.verify(obs, args.margin):   # margin >= 0: obstacle-free too
            print(f"contactmip iris: region at seed {s.seed} failed verification", file=sys.stderr)
            return 1
    (out / "regions.json").write_text(json.dumps(regions_json(steps), indent=1))
    written = [out / "regions.json"]
    if world.dim in (2, 3):
        written.append(plot_regions(
            out / "regions.png", world.obstacles, [s.result.region for s in steps],
            [s.result.ellipsoid for s in steps], [s.seed for s in steps], world.bounds,
            f"{len(steps)} IRIS regions, {len(world.obstacles)} obstacles"))
    if world.dim == 2 and len(steps) <= SEEDING_PANELS:
        written.append(plot_seeding(out / "seeding.png", result, world.obstacles, world.bounds))
    for k, s in enumerate(steps):
        print(f"region {k + 1}: seed {np.round(s.seed, 3).tolist()}  faces "
              f"{s.result.region.n_faces}  volume {s.result.region.volume:.4g}  iterations "
              f"{len(s.result.history)}  verified")
    if world.dim not in (2, 3):
        print(f"no figure for a {world.dim}-D world")
    elif world.dim == 2 and len(steps) > SEEDING_PANELS:
        print(f"no seeding figure for more than {SEEDING_PANELS} regions")
    print("wrote " + ", ".join(map(str, written)))
    return 0
