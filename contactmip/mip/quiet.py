"""Keep solver libraries from writing to the process's stdout.

HiGHS prints a banner when constructed and SoPlex (inside SCIP) prints tolerance warnings, both
at the C level, where ``contextlib.redirect_stdout`` cannot catch them; the file descriptor
itself is pointed at /dev/null for the duration.
"""
from __future__ import annotations

import os
import sys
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


def new_highs():
    """A HiGHS instance without its banner, with logging off."""
    import highspy

    with silenced_stdout():
        h = highspy.Highs()
    h.silent()
    return h
