"""`contactmip terrain` on bad input: refused with exit 2 and a message naming what to fix,
before the map is cast; the map's size is checked before any cell is allocated."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cli_runner import expect_refusal, run_cli_process
from contactmip.geometry import GeometryError, HeightmapError
from contactmip.geometry.heightmap import MAX_CELLS, Heightmap, cinderblock_scene, raycast_heightmap
from contactmip.geometry.terrain import TerrainOptions, terrain_regions

ARGS = [  # (options, message fragment)
    (["--resolution", "0"], "--resolution: 0 is outside [1e-06, 0.1]"),
    (["--resolution", "-0.05"], "--resolution: -0.05 is outside"),
    (["--resolution", "nan"], "'nan' is not a finite number"),
    (["--resolution", "inf"], "'inf' is not a finite number"),
    (["--resolution", "10"], "--resolution: 10 is outside"),
    (["--resolution", "fine"], "'fine' is not a number"),
    (["--resolution", "0.001"], "more than 200,000; use a resolution of at least 0.0042 m"),
    (["--foot", "0.25", "0.12", "--resolution", "0.005"],
     "more than 5,000 cells to segment into (x, y, yaw) regions; use a resolution of at least"),
    (["--regions", "0"], "--regions: 0 is outside [1, 100]"),
    (["--regions", "-2"], "--regions: -2 is outside"),
    (["--regions", "2.5"], "'2.5' is not an integer"),
    (["--foot", "0", "0"], "--foot: 0 must be greater than 0"),
    (["--foot", "-1", "0.1"], "--foot: -1 must be greater than 0"),
    (["--foot", "nan", "0.1"], "'nan' is not a finite number"),
    (["--foot", "0.25"], "--foot: expected 2 arguments"),
    (["--slope-filter", "laplace"], "invalid choice: 'laplace'"),
    (["--scene", "stairs"], "invalid choice: 'stairs'"),
]


@pytest.mark.parametrize("options, fragment", ARGS, ids=[" ".join(a) for a, _ in ARGS])
def test_bad_option_is_refused(options, fragment, tmp_path, capsys):
    expect_refusal(["terrain", *options, "--out", tmp_path], fragment, capsys)
    assert not (tmp_path / "terrain_regions.json").exists()


def test_unwritable_out_is_refused_before_the_map(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    expect_refusal(["terrain", "--out", blocker / "sub"], "is not writable", capsys)


def test_a_foot_that_fits_nowhere_is_refused_before_segmenting(tmp_path, capsys):
    expect_refusal(["terrain", "--resolution", "0.1", "--foot", "100", "100", "--out", tmp_path],
                   "foot fits nowhere on a 2.8 x 1.2 m map", capsys)


def test_the_hang_of_a_millimetre_map_is_refused(tmp_path):
    """--resolution 0.001 (3.4 million cells) ran for minutes before the size check."""
    code, text = run_cli_process(["terrain", "--resolution", "0.001", "--out", tmp_path],
                                 timeout=60)
    assert code == 2 and "Traceback" not in text and "cells" in text


@settings(max_examples=15, deadline=None)
@given(resolution=st.floats(min_value=1e-9, max_value=1.0))
def test_any_resolution_gives_a_bounded_map_or_names_the_limit(resolution):
    boxes, lower, upper = cinderblock_scene()
    try:
        hm = raycast_heightmap(boxes, lower, upper, resolution)
    except HeightmapError as err:
        assert "cells" in str(err) or "2 x 2" in str(err)
        return
    assert hm.heights.size <= MAX_CELLS and min(hm.shape) >= 2


def test_a_heightmap_too_large_to_segment_is_refused():
    hm = Heightmap(np.zeros((MAX_CELLS // 100 + 1, 101)), 0.01)
    with pytest.raises(HeightmapError, match="cells to segment"):
        terrain_regions(hm)


@pytest.mark.parametrize("field, value", [
    ("max_regions", 0), ("max_regions", -2), ("max_regions", 2.5), ("grid_stride", 0),
    ("yaw_slices", 0), ("max_slope", 0.0), ("max_slope", np.nan), ("max_step", -0.1),
    ("plane_distance", 0.0), ("plane_angle", 2.0), ("min_distance", -1.0),
    ("slope_filter", "laplace"), ("foot", (0.25,)), ("foot", (0.25, -0.1)),
    ("yaw_range", (1.0, -1.0)), ("max_regions", True)])
def test_terrain_options_name_a_bad_field(field, value):
    with pytest.raises(GeometryError, match=field):
        TerrainOptions(**{field: value})
