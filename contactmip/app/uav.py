"""`contactmip uav --scene NAME`: plan in a thesis scene, write a figure and a JSON report with
the exact verification (thesis 3.3)."""
from __future__ import annotations

import json
import sys

import numpy as np

from contactmip.app.argtypes import bounded, gap, nonnegative_int, writable_dir
from contactmip.errors import InputError

SCENES = ("simple", "random", "clusters", "forest", "office")


MAX_PIECES = 100      # models grow with pieces x regions; the thesis plans 6-7 pieces
MAX_REGIONS = 100
MAX_OBSTACLES = 1000


def register(sub) -> None:
    p = sub.add_parser("uav", help="mixed-integer UAV trajectories through convex regions (ch. 3)")
    p.add_argument("--scene", choices=SCENES, default="simple")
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
    p.add_argument("--out", default="out/uav", help="directory for the PNG and JSON files")
    p.set_defaults(func=run)


def run(args) -> int:
    from contactmip.uav import (InfeasiblePlanError, PlannerOptions, UAVError, flat_state, plan,
                                plan_faces, scenes, smooth)
    from contactmip.viz import uav as viz

    if args.obstacles is not None and args.scene != "random":
        raise InputError(f"--obstacles sets the random scene's obstacle count; the {args.scene} "
                         f"scene has fixed obstacles")
    out = writable_dir(args.out)
    rng = np.random.default_rng(args.seed)
    kw = {"n_obstacles": 5 if args.obstacles is None else args.obstacles} \
        if args.scene == "random" else {}
    if args.regions is not None and args.scene in ("random", "clusters"):
        kw["n_regions"] = args.regions
    scene = scenes.make(args.scene, rng, **kw)
    if args.regions is not None:
        scene.n_regions = args.regions
    opts = PlannerOptions(degree=args.degree, pieces=args.pieces or scene.pieces,
                          radius=scene.radius, gap=args.gap, time_limit=args.time_limit,
                          method=args.method)
    regions = scene.grow_regions()
    stem = f"{scene.name}-deg{args.degree}-seed{args.seed}"
    report = {"scene": scene.name, "seed": args.seed, "regions": len(regions),
              "obstacles": len(scene.obstacles), "iris_time": scene.iris_time}
    try:
        res = plan(regions, scene.boundary, opts)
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
                        plan_faces(scene.obstacles, scene.lower, scene.upper, scene.boundary, opts)))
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
    if args.smooth and len(trajs) > 1:
        states = [(label, flat_state(t, t.sample(100)[0])) for label, t in trajs[:2]]
        files.append(str(viz.plot_flatness(out / f"{stem}-flatness.png", states)))
    report["files"] = files
    (out / f"{stem}.json").write_text(json.dumps(report, indent=1))
    print("wrote", ", ".join(files + [str(out / f"{stem}.json")]))
    return 0 if all(report["results"][k]["verify"] and report["results"][k]["verify"]["ok"]
                    for k in report["results"]) else 1
