"""The command line: help lists the subcommands; the demo's mip section runs."""
import subprocess
import sys

from contactmip.cli import SUBCOMMANDS, main


def test_help_lists_every_subcommand(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for name in SUBCOMMANDS:
        assert name in out


def test_module_entry_point_runs():
    out = subprocess.run([sys.executable, "-m", "contactmip", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "mip" in out
