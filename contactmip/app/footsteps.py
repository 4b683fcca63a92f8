"""`contactmip footsteps`: plan on a built-in scene or a user's JSON scene; write plan.json and
a Fig. 2-2-style PNG."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from contactmip.app.argtypes import bounded, gap, nonnegative_int, writable_dir
from contactmip.errors import InputError

SCENES = ("random", "pedestal", "gap", "cinderblocks")
# the model has second-order cones: bnb (QP relaxations) cannot take it
BACKENDS = ("default", "scip", "gurobi")
MAX_STEPS = 100     # the model grows linearly; thesis plans take 10-30 steps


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


def run(args) -> int:
    from contactmip.footsteps import plan_footsteps

    out = writable_dir(args.out)
    if args.save_scene and Path(args.save_scene).is_dir():
        raise InputError(f"--save-scene {args.save_scene!r} is a folder; give a file name")
    problem = load_scene(args)
    if args.save_scene:
        problem.save(args.save_scene)
    plan = plan_footsteps(problem, args.backend, gap=args.gap, time_limit=args.time_limit)
    d = plan.to_dict()
    (out / "plan.json").write_text(json.dumps(d, indent=1))
    if not args.no_plot:
        from contactmip.viz.footsteps import plot_plan
        plot_plan(plan, out / "plan.png")
    print(json.dumps({"scene": problem.name, "status": plan.status, "objective": d["objective"],
                      "bound": d["bound"], "gap": d["gap"], "time": round(plan.time, 3),
                      "moves": plan.n_moves, "verify": d["verify"]["ok"], "out": str(out)}))
    if not d["verify"]["ok"]:
        print("contactmip footsteps: the plan fails its exact check: "
              + "; ".join(c["name"] for c in d["verify"]["checks"] if not c["ok"]), file=sys.stderr)
    return 0 if d["verify"]["ok"] else 1
