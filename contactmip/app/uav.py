"""`contactmip uav --scene NAME | --world FILE.json`: plan in a thesis scene or the user's world;
write a figure, a JSON report with the exact verification (thesis 3.3), each plan as JSON
(re-checked by `contactmip.uav.load_plan(FILE).verify()`) and as a sampled CSV, and with
--html FILE an interactive 3-D view.

FILE.json (contactmip.uav.world; docs/uav-world.md), the IRIS map format plus start and goal:
    {"lower": [0, 0, 0], "upper": [10, 6, 3],
     "obstacles": [[[x, y, z], ...], {"lower": [...], "upper": [...]}],  # vertex lists or boxes
     "start": [1, 1, 1.5],
     "goal": {"position": [9, 1, 1], "velocity": [0, 0, 0], "acceleration": [0, 0, 0]},
     "seeds": [[x, y, z], ...],          # optional: IRIS seeds after the start and the goal
     "regions": [{"A": [[...]], "b": [...]}],  # optional: ready-made regions (A x <= b)
     "n_regions": 6, "pieces": 6, "radius": 0.3, "name": "my-world"}   # optional
Every field is checked before any region is grown: an error names the field.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from contactmip.app.argtypes import bounded, gap, nonnegative_int, writable_dir, writable_file
from contactmip.errors import InputError

SCENES = ("simple", "random", "clusters", "forest", "office")


MAX_PIECES = 100      # models grow with pieces x regions; the thesis plans 6-7 pieces
MAX_REGIONS = 100
MAX_OBSTACLES = 1000


def register(sub) -> None:
    p = sub.add_parser("uav", help="mixed-integer UAV trajectories through convex regions (ch. 3)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scene", choices=SCENES, default="simple")
    where.add_argument("--world", metavar="FILE.json", default=None,
                       help="the user's world (format above) instead of a thesis scene")
    p.add_argument("--degree", type=int, choices=[1, 2, 3, 5], default=3,
                   help="piece degree (5 with --method cuts only)")
    p.add_argument("--method", choices=["cuts", "sos"], default="cuts",
                   help="sampled-time cuts (default) or the thesis' SOS mixed-integer model")
    p.add_argument("--smooth", action="store_true",
                   help="re-solve with degree-5 min-snap pieces, assignment fixed (thesis 3.2.5)")
    p.add_argument("--faces", action="store_true",
                   help="also solve the obstacle-face formulation (thesis 3.2.7), by --method")
    p.add_argument("--obstacles", type=bounded(int, 0, MAX_OBSTACLES), default=None,
                   help=f"random scene: obstacle count (0-{MAX_OBSTACLES}, default 5)")
    p.add_argument("--regions", type=bounded(int, 1, MAX_REGIONS), default=None,
                   help=f"override the scene's region count (1-{MAX_REGIONS})")
    p.add_argument("--pieces", type=bounded(int, 1, MAX_PIECES), default=None,
                   help=f"override the scene's piece count (1-{MAX_PIECES})")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--time-limit", type=bounded(float, 1e-3, 1e9), default=None,
                   help="seconds per mixed-integer solve, 0.001-1e9")
    p.add_argument("--gap", type=gap, default=0.01, help="relative gap to prove, in [0, 1) "
                                                         "(default 1 %%)")
    p.add_argument("--out", default="out/uav", help="directory for the PNG, JSON and CSV files")
    p.add_argument("--html", metavar="FILE.html", default=None,
                   help="also write an interactive 3-D view (opens offline in a browser)")
    p.set_defaults(func=run)


def load(args):
    """(scene, boundary conditions, the UAVWorld or None) of --world or --scene."""
    from contactmip.uav import load_world, scenes

    if args.world:
        world = load_world(args.world)
        if args.regions is not None:
            if world.regions:
                raise InputError("--regions sets how many regions IRIS grows; the world file "
                                 "gives its regions ready-made")
            world.scene.n_regions = args.regions
        return world.scene, world.boundary, world
    rng = np.random.default_rng(args.seed)
    kw = {"n_obstacles": 5 if args.obstacles is None else args.obstacles} \
        if args.scene == "random" else {}
    if args.regions is not None and args.scene in ("random", "clusters"):
        kw["n_regions"] = args.regions
    scene = scenes.make(args.scene, rng, **kw)
    if args.regions is not None:
        scene.n_regions = args.regions
    return scene, scene.boundary, None


def run(args) -> int:
    from contactmip.uav import (InfeasiblePlanError, PlannerOptions, UAVError, flat_state, plan,
                                plan_faces, save_plan, smooth, write_samples)
    from contactmip.viz import uav as viz

    if args.obstacles is not None and (args.world or args.scene != "random"):
        raise InputError(f"--obstacles sets the random scene's obstacle count; the "
                         f"{'world file' if args.world else args.scene + ' scene'} has fixed "
                         f"obstacles")
    out = writable_dir(args.out)
    html = writable_file(args.html) if args.html else None
    scene, boundary, given = load(args)
    opts = PlannerOptions(degree=args.degree, pieces=args.pieces or scene.pieces,
                          radius=scene.radius, gap=args.gap, time_limit=args.time_limit,
                          method=args.method)
    regions = given.safe_regions() if given else scene.grow_regions()
    stem = f"{scene.name}-deg{args.degree}-seed{args.seed}"
    report = {"scene": scene.name, "seed": args.seed, "regions": len(regions),
              "obstacles": len(scene.obstacles), "iris_time": scene.iris_time}
    try:
        res = plan(regions, boundary, opts)
    except (UAVError, InfeasiblePlanError) as err:
        report["error"] = f"{type(err).__name__}: {err}"
        (out / f"{stem}.json").write_text(json.dumps(report, indent=1))
        if isinstance(err, UAVError):        # the input cannot give a plan: exit 2, one line
            raise
        print(f"contactmip uav: {err}", file=sys.stderr)
        return 1
    results = [(f"degree {args.degree}", res)]
    if args.smooth and res.trajectory is not None:
        results.append(("degree 5 (min snap)", smooth(res)))
    if args.faces:
        results.append((f"faces, degree {args.degree}",
                        plan_faces(scene.obstacles, scene.lower, scene.upper, boundary, opts)))
    report["results"] = {}
    for label, r in results:
        entry = r.summary()
        entry["verify"] = r.verify().to_dict() if r.trajectory is not None else None
        report["results"][label] = entry
        ok = entry["verify"]["ok"] if entry["verify"] else False
        print(f"{label:>22}: {r.status:<10} cost {r.objective:.4g}  bound {r.bound:.4g}  "
              f"time {r.time:.2f} s  regions {r.region_sequence}  verified {ok}")
    trajs = [(label, r.trajectory) for label, r in results if r.trajectory is not None]
    title = f"{scene.name}: {len(regions)} regions, {len(scene.obstacles)} obstacles"
    if scene.dim == 2:
        png = viz.plot_2d(out / f"{stem}.png", scene.obstacles, regions, trajs, scene.lower,
                          scene.upper, scene.start, scene.goal, title)
    else:
        png = viz.plot_3d(out / f"{stem}.png", scene.obstacles, regions, trajs, scene.lower,
                          scene.upper, title)
    files = [str(png)]
    for (label, r), name in zip(results, ("plan", "snap-plan" if args.smooth else "faces-plan",
                                          "faces-plan")):
        if r.trajectory is not None:
            files += [str(save_plan(r, out / f"{stem}-{name}.json")),
                      str(write_samples(r, out / f"{stem}-{name}.csv"))]
    if html:
        from contactmip.viz.html import uav_page
        files.append(str(uav_page(html, scene.obstacles, regions,
                                  [(label, t.sample()[1]) for label, t in trajs], scene.lower,
                                  scene.upper, boundary.start, boundary.goal, title)))
    if args.smooth and len(trajs) > 1:
        states = [(label, flat_state(t, t.sample(100)[0])) for label, t in trajs[:2]]
        files.append(str(viz.plot_flatness(out / f"{stem}-flatness.png", states)))
    report["files"] = files
    (out / f"{stem}.json").write_text(json.dumps(report, indent=1))
    print("wrote", ", ".join(files + [str(out / f"{stem}.json")]))
    return 0 if all(report["results"][k]["verify"] and report["results"][k]["verify"]["ok"]
                    for k in report["results"]) else 1
