"""The --html pages of `uav`, `footsteps`, `terrain` and `simulate` render in a real browser:
each is opened offline in headless Chromium (software WebGL), must log no console message
(errors, uncaught exceptions, warnings) and must draw its 3-D scene: the screenshot holds many
colours and the page's own obstacle / region / link colour. The detector itself is checked on a
page that throws and on a page that draws nothing."""
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cli_runner import run_cli
from contactmip.viz import html as views

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists("/usr/bin/chromium")
                                        else None)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium: `make test` installs Debian's chromium where apt-get "
                             "exists; here it is absent and could not be installed")
EXAMPLE = Path(__file__).parents[1] / "contactmip" / "data" / "uav" / "example-world.json"
# messages Chromium itself logs while rendering with SwiftShader; anything else fails the page
BENIGN = ("willReadFrequently", "GPU stall due to ReadPixels")


def render(page: Path, tmp_path: Path) -> tuple[np.ndarray, list[str]]:
    """(screenshot RGB pixels, console lines) of ``page`` in headless Chromium, no network."""
    shot = tmp_path / f"{page.stem}.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           f"--user-data-dir={tmp_path / ('profile-' + page.stem)}", "--enable-logging=stderr",
           "--v=0", f"--screenshot={shot}", "--window-size=800,600",
           "--virtual-time-budget=8000", page.resolve().as_uri()]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert shot.exists(), p.stderr[-2000:]
    console = [line for line in p.stderr.splitlines()
               if ("CONSOLE" in line or "Uncaught" in line)
               and not any(b in line for b in BENIGN)]
    return np.asarray(Image.open(shot).convert("RGB")), console


def rgb(colour: str) -> np.ndarray:
    return np.array([int(v) for v in re.findall(r"\d+", colour)])


def assert_drawn(page: Path, tmp_path: Path, colour: str) -> None:
    text = page.read_text()
    assert "plotly" in text.lower() and not re.search(r"<script[^>]+src=\"https?:", text), \
        "the page must embed its JavaScript, not load it"
    pixels, console = render(page, tmp_path)
    assert not console, console
    flat = pixels.reshape(-1, 3)
    assert len(np.unique(flat, axis=0)) > 200, "the screenshot is nearly blank"
    near = np.abs(flat.astype(int) - rgb(colour)).max(axis=1) <= 40
    assert near.sum() > 300, f"the scene's colour {colour} covers only {near.sum()} pixels"


def test_the_detector_sees_a_console_error_and_a_blank_page(tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text("<html><body><script>throw new Error('boom');</script></body></html>")
    pixels, console = render(bad, tmp_path)
    assert any("Uncaught Error: boom" in line for line in console)
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) < 10


def test_uav_world_page(tmp_path, capsys):
    page = tmp_path / "uav.html"
    code, text = run_cli(["uav", "--world", EXAMPLE, "--degree", "1", "--out", tmp_path,
                          "--html", page], capsys)
    assert code == 0, text
    assert_drawn(page, tmp_path, views.OBSTACLE)


def test_footsteps_page(tmp_path, capsys):
    page = tmp_path / "footsteps.html"
    code, text = run_cli(["footsteps", "--scene", "random", "--time-limit", "30", "--no-plot",
                          "--out", tmp_path, "--html", page], capsys)
    assert code == 0, text
    assert_drawn(page, tmp_path, views.FEET["right"])


def test_terrain_page(tmp_path, capsys):
    page = tmp_path / "terrain.html"
    code, text = run_cli(["terrain", "--out", tmp_path, "--html", page], capsys)
    assert code == 0, text
    assert_drawn(page, tmp_path, views.PATHS[2])      # region 2's colour


def test_simulate_page_animates_the_forces(tmp_path, capsys):
    """The cart-pole thrown into the right wall (the command's example): the page has one frame
    per 1/fps s, and some frame draws a force arrow (the wall pushes back)."""
    page = tmp_path / "simulate.html"
    code, text = run_cli(["simulate", "--model", "cartpole", "--seconds", "1.2", "--fps", "10",
                          "--out", tmp_path, "--html", page], capsys)
    assert code == 0, text
    html = page.read_text()
    assert len(re.findall(r'"traces":\[', html)) == 13        # frames at 0, 0.1, ..., 1.2 s
    arrows = re.findall(r'"name":"contact forces","x":\[([^\]]*)\]', html)
    assert len(arrows) == 14 and arrows[0] == ""            # the first view and frame 0: none
    assert any(a for a in arrows), "no frame draws a force arrow"
    assert_drawn(page, tmp_path, views.PATHS[0])
