"""The `contactmip` command: one subcommand per system, each registered by its own module."""
from __future__ import annotations

import argparse
import importlib
import sys

from contactmip.errors import ContactMipError

# subcommand -> module with `register(subparsers)`; a module adds its parser and a `func`
SUBCOMMANDS = {
    "mip": "contactmip.app.mip",
    "simulate": "contactmip.app.simulate",
    "demo": "contactmip.app.demo",
    "iris": "contactmip.app.iris",
    "terrain": "contactmip.app.terrain",
    "footsteps": "contactmip.app.footsteps",
    "uav": "contactmip.app.uav",
    "lvis": "contactmip.app.lvis",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="contactmip",
        description="Contact-aware planning and control with mixed-integer optimisation.")
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s {importlib.import_module('contactmip').__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in SUBCOMMANDS.values():
        importlib.import_module(module).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except ContactMipError as err:  # every typed error: one line naming what is wrong, no traceback
        print(f"contactmip {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
