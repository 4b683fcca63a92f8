"""Runs `contactmip` in-process for the bad-input tables: exit code and everything printed."""
import subprocess
import sys

from contactmip.app.cli import main


def run_cli(argv, capsys) -> tuple[int, str]:
    """(exit code, stdout + stderr); argparse's own refusals exit through SystemExit."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as stop:
        code = stop.code
    out = capsys.readouterr()
    return code, out.out + out.err


def run_cli_process(argv, timeout: float) -> tuple[int, str]:
    """The command in its own process, killed after ``timeout`` s (a guard against hangs)."""
    p = subprocess.run([sys.executable, "-m", "contactmip", *map(str, argv)],
                       capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout + p.stderr


def expect_refusal(argv, fragment, capsys) -> str:
    code, text = run_cli(argv, capsys)
    assert "Traceback" not in text, text
    assert code == 2, (code, text)
    assert fragment in text, text
    return text
