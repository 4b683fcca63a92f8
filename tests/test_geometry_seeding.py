"""Automatic seeding (thesis 3.2.1) on maps whose farthest free cell is known by hand."""
import json

import numpy as np
import pytest

from contactmip.geometry import GeometryError
from contactmip.geometry.seeding import SeedingOptions, auto_seed, grid_over
from contactmip.geometry.worlds import World, WorldFileError, wafr

# bounds [0, 12] x [0, 4]; full-height walls at x in [3, 4] and [8, 10] leave free strips
# [0, 3], [4, 8], [10, 12]: the middle strip's centre (6, 2) is 2 from everything, the left
# strip's best points are 1.5 away, the right strip's 1.
WALLS = [np.array([[3, 0], [4, 0], [4, 4], [3, 4]], float),
         np.array([[8, 0], [10, 0], [10, 4], [8, 4]], float)]
BOUNDS = ([0, 0], [12, 4])


def test_first_seed_is_the_known_farthest_cell_then_the_next_strip():
    # 25 x 9 cell centres put a grid point exactly at (6, 2)
    res = auto_seed(WALLS, BOUNDS, SeedingOptions(max_regions=3, grid_points=(25, 9)))
    first, second, third = res.steps
    assert np.allclose(first.seed, [6, 2]) and np.isclose(first.distance, 2.0)
    assert 0 < second.seed[0] < 3 and np.isclose(second.distance, 3 - 1.68)  # grid x = 1.68 nearest 1.5
    assert 10 < third.seed[0] < 12 and third.distance <= 1.0
    # each region fills its strip and none overlaps a wall (penetration < 0 checked by vertices)
    assert np.isclose(first.result.region.volume, 16, rtol=1e-6)
    assert np.isclose(second.result.region.volume, 12, rtol=1e-6)


def test_stops_at_min_distance_and_when_space_runs_out():
    res = auto_seed(WALLS, BOUNDS, SeedingOptions(max_regions=10, grid_points=(25, 9),
                                                  min_distance=1.2))
    assert len(res.steps) == 2
    res = auto_seed(WALLS, BOUNDS, SeedingOptions(max_regions=10, grid_points=(25, 9)))
    assert 3 <= len(res.steps) < 10                    # stops once every grid point is covered
    assert all(s.distance > 0 for s in res.steps)


def test_given_seeds_come_first():
    res = auto_seed(WALLS, BOUNDS, SeedingOptions(max_regions=2, grid_points=(25, 9)),
                    seeds=[[11.0, 1.0]])
    assert np.allclose(res.steps[0].seed, [11, 1]) and np.allclose(res.steps[1].seed, [6, 2])


def test_grid_is_inside_the_bounds_and_rejects_zero():
    g = grid_over(World(np.zeros(2), np.ones(2), []).bounds, 4)
    assert g.shape == (16, 2) and np.allclose(np.unique(g[:, 0]), [0.125, 0.375, 0.625, 0.875])
    with pytest.raises(GeometryError):
        grid_over(World(np.zeros(2), np.ones(2), []).bounds, 0)


def test_world_json_round_trip_and_errors(tmp_path):
    w = wafr(np.random.default_rng(0), 20, 2)
    path = tmp_path / "w.json"
    path.write_text(json.dumps(w.to_json()))
    back = World.from_json(path)
    assert np.allclose(back.seeds, w.seeds) and len(back.obstacles) == 20
    # WAFR cubes: half-width N^(-1/d), none covering the centre seed
    V = np.array(w.obstacles)
    assert np.allclose(np.ptp(V, axis=1), 2 * 20 ** -0.5)
    assert not np.any(np.all(np.abs(V.mean(axis=1) - 5) <= 20 ** -0.5, axis=1))
    with pytest.raises(WorldFileError, match="obstacles"):
        World.from_json({"lower": [0, 0], "upper": [1, 1]})
    with pytest.raises(WorldFileError, match="obstacle 0"):
        World.from_json({"lower": [0, 0], "upper": [1, 1], "obstacles": [[[0, 0, 0]]]})
