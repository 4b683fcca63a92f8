"""`contactmip mip solve FILE`: solve a model file (.lp / .mps) and print one JSON line."""
from __future__ import annotations

import json
import sys

from contactmip.app import argtypes
from contactmip.errors import ContactMipError

from contactmip.mip import BACKENDS


def register(sub) -> None:
    p = sub.add_parser("mip", help="mixed-integer models: solve .lp/.mps files")
    mip_sub = p.add_subparsers(dest="mip_command", metavar="ACTION", required=True)
    s = mip_sub.add_parser("solve", help="solve a .lp or .mps file (quadratic objective and cones allowed)")
    s.add_argument("file", help="model file: .lp, .mps (optionally .gz)")
    s.add_argument("--backend", choices=["auto", *sorted(BACKENDS)], default="auto",
                   help="auto (default): the default back-end for the model's class")
    s.add_argument("--time-limit", type=argtypes.bounded(float, 1e-3, 1e9), default=None,
                   help="seconds, 0.001 to 1e9")
    s.add_argument("--gap", type=argtypes.gap, default=1e-4,
                   help="relative gap to prove, in [0, 1) (default 1e-4)")
    s.add_argument("--threads", type=argtypes.positive_int, default=1)
    s.add_argument("--json", action="store_true", help="print one JSON line (default: a short table)")
    s.add_argument("--solution", metavar="FILE", help="write the incumbent as JSON {name: value}")
    s.set_defaults(func=run_solve)


def run_solve(args) -> int:
    from contactmip.mip import solve
    from contactmip.mip.io import read_model

    try:
        if args.solution:
            argtypes.writable_file(args.solution)
        std = read_model(args.file)
        result = solve(std, args.backend, time_limit=args.time_limit, gap=args.gap,
                       threads=args.threads)
    except ContactMipError as err:
        if not args.json:
            raise  # one line on stderr, exit 2 (contactmip.app.cli)
        print(json.dumps({"status": "error", "message": str(err)}))
        return 2
    summary = result.summary()
    if args.solution:
        if result.x is None:
            print(f"no incumbent ({result.status}): {args.solution} not written", file=sys.stderr)
        else:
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
