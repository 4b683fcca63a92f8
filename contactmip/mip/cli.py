"""`contactmip mip solve FILE`: solve a model file (.lp / .mps) and print one JSON line."""
from __future__ import annotations

import json
import sys

from .solve import BACKENDS


def register(sub) -> None:
    p = sub.add_parser("mip", help="mixed-integer models: solve .lp/.mps files")
    mip_sub = p.add_subparsers(dest="mip_command", metavar="ACTION", required=True)
    s = mip_sub.add_parser("solve", help="solve a .lp or .mps file (quadratic objective and cones allowed)")
    s.add_argument("file", help="model file: .lp, .mps (optionally .gz)")
    s.add_argument("--backend", choices=sorted(BACKENDS), default="scip")
    s.add_argument("--time-limit", type=float, default=None, help="seconds")
    s.add_argument("--gap", type=float, default=1e-4, help="relative gap to prove (default 1e-4)")
    s.add_argument("--threads", type=int, default=1)
    s.add_argument("--tighten", choices=["none", "propagate", "lp"], default="none",
                   help="bound tightening before solving")
    s.add_argument("--json", action="store_true", help="print one JSON line (default: a short table)")
    s.add_argument("--solution", metavar="FILE", help="write the incumbent as JSON {name: value}")
    s.set_defaults(func=run_solve)


def run_solve(args) -> int:
    from .errors import BackendUnavailable, ModelError
    from .io import read_model
    from .solve import solve

    try:
        std = read_model(args.file)
        result = solve(std, args.backend, time_limit=args.time_limit, gap=args.gap,
                       threads=args.threads)
    except (ModelError, BackendUnavailable, OSError) as err:
        print(json.dumps({"status": "error", "message": str(err)}) if args.json else f"error: {err}",
              file=sys.stdout if args.json else sys.stderr)
        return 2
    summary = result.summary()
    if args.solution and result.x is not None:
        with open(args.solution, "w") as fh:
            json.dump({std.names(j): float(v) for j, v in enumerate(result.x)}, fh, indent=1)
    if args.json:
        print(json.dumps(summary))
    else:
        for k in ("status", "objective", "bound", "gap", "time", "nodes", "backend"):
            print(f"{k:>10}: {summary[k]}")
        if result.message:
            print(f"{'message':>10}: {result.message}")
    return 0 if result.status in ("optimal", "time_limit", "infeasible", "unbounded") else 1
