"""Argument types and checks shared by every `contactmip` command (the command-line layer only).

Each type is an ``argparse`` ``type=`` callable: it returns the parsed value or raises
``argparse.ArgumentTypeError`` with a message naming what would be accepted, so a bad value is
refused by the parser, before any computation starts.
"""
from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from contactmip.errors import InputError


def _number(text: str, kind):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}")
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _at_least(kind, lo, strict: bool = False):
    """A type accepting ``kind`` values >= ``lo`` (> ``lo`` when ``strict``)."""
    def parse(text: str):
        value = _number(text, kind)
        shown = f"{value}" if kind is int else f"{value:g}"
        if value < lo or (strict and value == lo):
            raise argparse.ArgumentTypeError(
                f"{shown} must be {'greater than' if strict else 'at least'} {lo}")
        return value
    return parse


positive_int = _at_least(int, 1)  # an integer >= 1
nonnegative_int = _at_least(int, 0)  # an integer >= 0
positive_float = _at_least(float, 0, strict=True)  # a finite number > 0
nonnegative_float = _at_least(float, 0)  # a finite number >= 0


def finite_float(text: str) -> float:
    """Any finite number (no NaN, no infinity)."""
    return _number(text, float)


def gap(text: str) -> float:
    """A relative optimality gap in [0, 1)."""
    value = _number(text, float)
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"{value:g} is not a relative gap in [0, 1)")
    return value


def bounded(kind, lo=None, hi=None):
    """A type accepting ``kind`` values in [lo, hi] (either end may be None)."""
    def parse(text: str):
        value = _number(text, kind)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(
                f"{value:g} is outside [{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]")
        return value
    parse.__name__ = f"{kind.__name__} in [{lo}, {hi}]"
    return parse


def writable_dir(path: str | os.PathLike) -> Path:
    """Create ``path`` (and parents) if needed and check a file can be written there, so an
    unwritable ``--out`` fails before the computation instead of after it."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-check-"):
            pass
    except OSError as err:
        raise InputError(f"output folder {str(out)!r} is not writable: {err.strerror or err}") from None
    return out


def writable_file(path: str | os.PathLike) -> Path:
    """An output file: not a folder, in a folder that is (made) writable (:func:`writable_dir`),
    so a bad ``--solution`` path fails before the computation instead of after it."""
    out = Path(path)
    if out.is_dir():
        raise InputError(f"output file {str(out)!r} is a folder")
    writable_dir(out.parent)
    return out
