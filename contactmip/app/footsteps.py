"""`contactmip footsteps`: plan on a built-in scene or a user's JSON scene; write plan.json and
a Fig. 2-2-style PNG."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from contactmip.app.argtypes import bounded, gap, nonnegative_int, writable_dir, writable_file
from contactmip.errors import InputError
from contactmip.footsteps.problem import MAX_STEPS

SCENES = ("random", "pedestal", "gap", "cinderblocks")
# the model has second-order cones: bnb (QP relaxations) cannot take it
BACKENDS = ("default", "scip", "gurobi")


def register(subparsers) -> None:
    p = subparsers.add_parser("footsteps", help="mixed-integer footstep planning (thesis ch. 2)")
    p.add_argument("--scene", default="random",
                   help=f"one of {', '.join(SCENES)}, or a scene FILE.json (format: "
                        "contactmip.footsteps.problem)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="random scene seed")
    p.add_argument("--steps", type=bounded(int, 2, MAX_STEPS), default=None,
                   help=f"free steps N, 2-{MAX_STEPS} (scene default otherwise)")
    p.add_argument("--pedestal", choices=["low", "high", "climb"], default="low",
                   help="pedestal scene variant (Fig. 2-6)")
    p.add_argument("--variant", choices=["july2014", "nov2014"], default=None,
                   help="robot parameters (default: the scene's, July 2014)")
    p.add_argument("--backend", choices=BACKENDS, default="default",
                   help="scip (default) or gurobi")
    p.add_argument("--gap", type=gap, default=1e-3, help="relative gap to prove, in [0, 1) "
                                                         "(default 0.1%%)")
    p.add_argument("--time-limit", type=bounded(float, 1e-3, 1e9), default=60.0,
                   help="seconds, 0.001-1e9 (SCIP refuses more than 1e20)")
    p.add_argument("--out", default="out/footsteps", help="output directory")
    p.add_argument("--save-scene", metavar="FILE.json", help="also write the scene as JSON")
    p.add_argument("--no-plot", action="store_true")
    p.add_argument("--html", metavar="FILE.html", default=None,
                   help="also write an interactive 3-D view (opens offline in a browser)")
    p.set_defaults(func=run)


def load_scene(args):
    import numpy as np

    from contactmip.footsteps import FootstepProblem, RobotParams, scenes, terrain_scenes

    overrides = {"n_steps": args.steps}
    if args.variant:
        overrides["robot"] = getattr(RobotParams, args.variant)()
    if args.scene == "random":
        pb = scenes.random_stepping_stones(np.random.default_rng(args.seed))
    elif args.scene == "pedestal":
        pb = scenes.pedestal(args.pedestal)
    elif args.scene == "gap":
        pb = terrain_scenes.narrow_gap()
    elif args.scene == "cinderblocks":
        pb = terrain_scenes.cinderblocks()
    elif not Path(args.scene).exists():
        raise InputError(f"--scene {args.scene!r} is neither one of {', '.join(SCENES)} nor an "
                         f"existing file")
    else:
        return FootstepProblem.load(args.scene, **overrides)
    return pb.with_(**{k: v for k, v in overrides.items() if v is not None})


def html_view(plan, path):
    """The plan in 3-D: regions on their planes, each step as a sole (a foot's half-length is the
    scenes' FOOT_MARGIN; the width is for drawing) at its pose."""
    import numpy as np

    from contactmip.footsteps.scenes import FOOT_MARGIN
    from contactmip.viz.footsteps import region_outline
    from contactmip.viz.html import footsteps_page

    polygons = []
    for r in plan.problem.regions:
        V = region_outline(r)
        n, p = r.normal, r.point
        polygons.append(np.column_stack([V, p[2] - (n[0] * (V[:, 0] - p[0])
                                                    + n[1] * (V[:, 1] - p[1])) / n[2]]))
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [FOOT_MARGIN, FOOT_MARGIN / 2]
    soles = []
    for s in plan.steps:
        x, y, z, yaw = s.pose
        R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        soles.append(np.column_stack([corners @ R.T + [x, y], np.full(4, z + 0.005)]))
    pb = plan.problem
    return footsteps_page(path, polygons, plan.poses, [s.foot for s in plan.steps], pb.goal, soles,
                          f"{pb.name}: {plan.n_moves} steps, cost {plan.objective:.3g}, "
                          f"gap {plan.gap:.2%}")


def run(args) -> int:
    from contactmip.footsteps import plan_footsteps

    out = writable_dir(args.out)
    if args.save_scene and Path(args.save_scene).is_dir():
        raise InputError(f"--save-scene {args.save_scene!r} is a folder; give a file name")
    html = writable_file(args.html) if args.html else None
    problem = load_scene(args)
    if args.save_scene:
        problem.save(args.save_scene)
    plan = plan_footsteps(problem, args.backend, gap=args.gap, time_limit=args.time_limit)
    d = plan.to_dict()
    (out / "plan.json").write_text(json.dumps(d, indent=1))
    if not args.no_plot:
        from contactmip.viz.footsteps import plot_plan
        plot_plan(plan, out / "plan.png")
    if html and plan.steps:
        html_view(plan, html)
    print(json.dumps({"scene": problem.name, "status": plan.status, "objective": d["objective"],
                      "bound": d["bound"], "gap": d["gap"], "time": round(plan.time, 3),
                      "moves": plan.n_moves, "verify": d["verify"]["ok"], "out": str(out)}))
    if not d["verify"]["ok"]:
        print("contactmip footsteps: the plan fails its exact check: "
              + "; ".join(c["name"] for c in d["verify"]["checks"] if not c["ok"]), file=sys.stderr)
    return 0 if d["verify"]["ok"] else 1
