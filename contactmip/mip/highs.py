"""A silent HiGHS instance: its constructor prints a banner to the process's stdout (at the C
level, so ``contextlib.redirect_stdout`` cannot catch it); the file descriptor is redirected
while it is built."""
from __future__ import annotations

import os
import sys


def new_highs():
    import highspy

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.silent()
    return h
