"""Keep solver libraries from writing noise to the process's stdout and stderr.

HiGHS prints a banner when constructed (:func:`contactmip.mip.adapters.new_highs`) and SCIP its log, at the C level, where
``contextlib.redirect_stdout`` cannot catch them; the file descriptor itself is pointed at
/dev/null for the duration. SoPlex (inside SCIP) writes "Cannot set feasibility tolerance ...
without GMP" to stderr, up to hundreds of times in a long solve: :func:`filtered_stderr` drops
the lines it is told to and writes every other line back.
"""
from __future__ import annotations

import os
import sys
import tempfile
from contextlib import contextmanager


@contextmanager
def silenced_stdout():
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


@contextmanager
def filtered_stderr(drop: tuple[str, ...]):
    """fd 2 goes to a temporary file for the duration; afterwards its lines containing none of
    ``drop`` are written to stderr, so real errors are kept."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            kept = [line for line in tmp.read().decode(errors="replace").splitlines(keepends=True)
                    if not any(d in line for d in drop)]
            if kept:
                sys.stderr.write("".join(kept))

