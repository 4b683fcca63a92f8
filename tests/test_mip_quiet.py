"""Solver noise at the file-descriptor level: SoPlex's GMP tolerance warning is dropped from
stderr, every other line written there is kept."""
import os

from contactmip.mip.backends.scip import SOPLEX_NOISE
from contactmip.mip.quiet import filtered_stderr, silenced_stdout


def test_filtered_stderr_drops_only_the_listed_lines(capfd):
    with filtered_stderr(SOPLEX_NOISE):
        os.write(2, b"Cannot set feasibility tolerance to small value 1e-12 without GMP - using 1e-10.\n")
        os.write(2, b"ERROR: something real\n")
    err = capfd.readouterr().err
    assert "ERROR: something real" in err and "Cannot set" not in err


def test_silenced_stdout_hides_writes_to_fd_1(capfd):
    with silenced_stdout():
        os.write(1, b"banner\n")
    os.write(1, b"after\n")
    assert capfd.readouterr().out == "after\n"
