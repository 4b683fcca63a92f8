"""The command line: help lists the subcommands; the demo's mip section runs."""
import subprocess
import sys

from contactmip.app.cli import SUBCOMMANDS, main


def test_help_lists_every_subcommand(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for name in SUBCOMMANDS:
        assert name in out


def test_module_entry_point_runs():
    out = subprocess.run([sys.executable, "-m", "contactmip", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "mip" in out


def test_mip_solve_prints_one_json_line(tmp_path, capsys):
    import json

    import numpy as np

    from contactmip.mip import Model, solve
    from contactmip.mip.io import write_model

    m = Model()
    x = m.add_vars(3, lb=-2, ub=2, name="x")
    z = m.add_vars(3, kind="binary", name="z")
    m.implies(z, x >= 1)
    m.add(z.sum() == 2)
    m.add_cost_squares(x - np.array([0.2, 1.5, -0.4]))
    std = m.compile()
    path = tmp_path / "tiny.mps"
    write_model(std, path)
    assert main(["mip", "solve", str(path), "--json", "--gap", "1e-6"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    out = json.loads(lines[0])
    assert {"status", "objective", "bound", "gap", "time", "nodes"} <= set(out)
    assert out["status"] == "optimal"
    # by hand: z = (1, 1, 0) puts x0 at 1 (cost .64), x1 at 1.5, x2 at -0.4 -> 0.64
    assert abs(out["objective"] - 0.64) < 1e-6
    assert abs(out["objective"] - solve(std, "scip", gap=1e-6).objective) < 1e-6
    assert out["bound"] <= out["objective"] + 1e-9


def test_mip_solve_reports_a_bad_file(tmp_path, capsys):
    import json
    bad = tmp_path / "bad.mps"
    bad.write_text("NAME x\nROWS\n N obj\nCOLUMNS\n    x obj notanumber\nENDATA\n")
    assert main(["mip", "solve", str(bad), "--json"]) == 2
    out = json.loads(capsys.readouterr().out.strip())
    assert out["status"] == "error" and "bad.mps" in out["message"]


def test_a_typed_error_is_one_line_and_exit_2(monkeypatch, capsys):
    """Any ContactMipError raised by a command ends as one stderr line and exit code 2."""
    import contactmip.app.mip
    from contactmip.errors import InputError

    def boom(args):
        raise InputError("--thing must be positive")

    monkeypatch.setattr(contactmip.app.mip, "run_solve", boom)
    assert main(["mip", "solve", "x.lp"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["contactmip mip: error: --thing must be positive"]


def test_shared_argument_types_refuse_bad_values(tmp_path):
    import argparse

    import pytest

    from contactmip.app import argtypes
    from contactmip.errors import InputError
    table = [(argtypes.positive_int, "0"), (argtypes.positive_int, "-3"), (argtypes.positive_int, "2.5"),
             (argtypes.nonnegative_int, "-1"), (argtypes.finite_float, "nan"),
             (argtypes.finite_float, "inf"), (argtypes.positive_float, "0"),
             (argtypes.positive_float, "-1e-3"), (argtypes.nonnegative_float, "-1"),
             (argtypes.gap, "-1"), (argtypes.gap, "1"), (argtypes.gap, "nan"),
             (argtypes.bounded(float, 0.5, 2.0), "3"), (argtypes.positive_int, "abc")]
    for parse, text in table:
        with pytest.raises(argparse.ArgumentTypeError):
            parse(text)
    assert argtypes.positive_int("3") == 3 and argtypes.gap("0.01") == 0.01
    assert argtypes.writable_dir(tmp_path / "a" / "b").is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InputError, match="not writable"):
        argtypes.writable_dir(blocker / "sub")
