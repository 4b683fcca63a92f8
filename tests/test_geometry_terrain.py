"""Terrain: ray-cast heightmaps, safe cells, planes of regions, and (x, y, yaw) regions."""
import numpy as np
import pytest
from scipy.optimize import linprog

from contactmip.geometry import HeightmapError, SeedInObstacleError, iris
from contactmip.geometry.cspace import rectangle, yaw_obstacles
from contactmip.geometry.heightmap import CINDER_BLOCK, Heightmap, OrientedBox, raycast_heightmap
from contactmip.geometry.terrain import (TerrainOptions, neighbour_steps, safe_cells,
                                         slope_angles, terrain_regions)


def test_raycast_of_a_block_and_a_tilted_block():
    L, W, H = CINDER_BLOCK
    hm = raycast_heightmap([OrientedBox((0, 0, H / 2), CINDER_BLOCK)], [-0.5, -0.5], [0.5, 0.5], 0.01)
    top = np.abs(hm.centres() - 0).max(axis=-1)
    on = (np.abs(hm.centres()[..., 0]) < L / 2 - 0.01) & (np.abs(hm.centres()[..., 1]) < W / 2 - 0.01)
    assert np.allclose(hm.heights[on], H) and np.allclose(hm.heights[top > 0.3], 0)
    tilt = np.deg2rad(15)
    hm = raycast_heightmap([OrientedBox((0, 0, 0.2), CINDER_BLOCK, (0, tilt, 0))], [-0.1, -0.05],
                           [0.1, 0.05], 0.01)
    gx = np.gradient(hm.heights, 0.01, axis=1)[2:-2, 2:-2]
    assert np.allclose(np.abs(gx), np.tan(tilt), atol=1e-9)


def test_slope_filters_agree_on_a_plane():
    hm = Heightmap(np.fromfunction(lambda i, j: 0.3 * 0.02 * j, (20, 20)), 0.02)
    for method in ("gradient", "sobel"):
        assert np.allclose(slope_angles(hm, method), np.arctan(0.3))
    steep = Heightmap(np.fromfunction(lambda i, j: 1.2 * 0.02 * j, (20, 20)), 0.02)
    assert not safe_cells(steep).any() and safe_cells(hm).all()


def test_step_edge_is_unsafe_by_the_neighbour_test_only():
    H = np.zeros((20, 40))
    H[:, 20:] = 0.05
    hm = Heightmap(H, 0.05)
    assert np.allclose(neighbour_steps(hm)[:, 19:21], 0.05)
    safe = safe_cells(hm)
    assert not safe[:, 19:21].any() and safe[:, :19].all() and safe[:, 21:].all()
    assert safe_cells(hm, TerrainOptions(max_step=None)).all()   # 26.6 deg < 40: slope passes


def test_unknown_cells_are_unsafe_and_bad_maps_rejected():
    H = np.zeros((10, 10))
    H[4, 4] = np.nan
    safe = safe_cells(Heightmap(H, 0.05))
    assert not safe[3:6, 3:6].any() and safe[0, 0]
    with pytest.raises(HeightmapError):
        Heightmap(np.full((5, 5), np.nan), 0.05)
    with pytest.raises(HeightmapError):
        Heightmap(np.zeros((5, 5)), -1.0)
    with pytest.raises(HeightmapError):
        Heightmap(np.zeros(5), 0.05)


def test_flat_block_gives_one_region_on_its_plane():
    hm = Heightmap(np.full((30, 40), 0.146), 0.05, (1.0, 2.0))
    res = terrain_regions(hm)
    assert len(res.regions) == 1
    r = res.regions[0]
    assert np.allclose(r.normal, [0, 0, 1]) and np.isclose(r.z_at(1.7, 2.3), 0.146)
    assert np.isclose(r.polytope.volume, 2.0 * 1.5, rtol=1e-6)
    assert np.allclose(np.linalg.norm(r.A, axis=1), 1)


def test_sloped_plane_is_followed():
    hm = Heightmap(np.fromfunction(lambda i, j: 0.1 + 0.05 * 0.2 * j - 0.05 * 0.1 * i,
                                   (30, 30)), 0.05)
    r = terrain_regions(hm).regions[0]
    X, Y = np.meshgrid(np.linspace(0.2, 1.2, 5), np.linspace(0.2, 1.2, 5))
    assert np.allclose(r.z_at(X, Y), 0.1 + 0.2 * X - 0.1 * Y, atol=1e-9)


def test_five_cm_step_splits_regions():
    H = np.zeros((30, 60))
    H[:, 30:] = 0.05
    hm = Heightmap(H, 0.05)
    res = terrain_regions(hm)
    assert len(res.regions) >= 2
    C = hm.centres()
    for r in res.regions:
        inside = r.contains(C[..., 0], C[..., 1])
        assert inside.any()
        levels = np.unique(H[inside])
        assert levels.size == 1                           # never across the edge
        assert np.allclose(r.z_at(C[..., 0][inside], C[..., 1][inside]), levels[0])
    assert {round(r.point[2], 3) for r in res.regions} == {0.0, 0.05}


def rect_overlap_depth(P, Q):
    """max t: a point of conv(P) and of conv(Q) coincide with depth t into Q's H-form (LP)."""
    from contactmip.geometry import Polytope
    HQ = Polytope.from_vertices(Q)
    k = len(P)
    res = linprog(np.r_[np.zeros(k), -1], A_ub=np.hstack([HQ.A @ P.T, np.ones((HQ.n_faces, 1))]),
                  b_ub=HQ.b, A_eq=np.r_[np.ones(k), 0][None], b_eq=[1],
                  bounds=[(0, None)] * k + [(None, None)], method="highs")
    return -res.fun


WALLS = [np.array([[1, 0.25], [1.4, 0.25], [1.4, 2], [1, 2]]),      # a 0.5 m gap in y
         np.array([[1, -2], [1.4, -2], [1.4, -0.25], [1, -0.25]])]
BODY = (0.3, 0.7)                                                     # 0.3 deep, 0.7 wide


def sample_configurations(region, rng, k):
    V = region.vertices
    return rng.dirichlet(np.ones(len(V)), size=k) @ V


def assert_body_clear(configs):
    corners = rectangle(*BODY)
    for x, y, yaw in configs:
        R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        for wall in WALLS:                                  # independent overlap LP
            assert rect_overlap_depth(corners @ R.T + [x, y], wall) <= 1e-7


def test_narrow_gap_forces_a_sideways_body():
    obstacles = yaw_obstacles(WALLS, rectangle(*BODY), -np.pi, np.pi, 36)
    bounds = ([0, -1, -np.pi], [2.4, 1, np.pi])
    with pytest.raises(SeedInObstacleError):               # facing the gap square-on
        iris(obstacles, np.array([1.2, 0.0, 0.0]), bounds)
    r = iris(obstacles, np.array([1.2, 0.0, np.pi / 2]), bounds)
    configs = sample_configurations(r.region, np.random.default_rng(0), 200)
    assert_body_clear(configs)
    in_gap = configs[(configs[:, 0] > 1.0) & (configs[:, 0] < 1.4)]
    assert len(in_gap) and np.all(np.abs(in_gap[:, 2] - np.pi / 2) < np.deg2rad(20))


def test_terrain_regions_with_a_body_are_collision_free():
    hm = Heightmap(np.zeros((12, 40)), 0.05, (0.2, -0.275))
    res = terrain_regions(hm, TerrainOptions(max_regions=3, yaw_slices=24), body=(BODY, WALLS))
    rng = np.random.default_rng(1)
    assert res.regions and all(r.A.shape[1] == 3 for r in res.regions)
    for r in res.regions:
        assert_body_clear(sample_configurations(r.polytope, rng, 40))
