"""Scenes whose regions come from :mod:`contactmip.geometry`: the Fig. 2-8 narrow gap (IRIS in
the (x, y, yaw) configuration space of the robot's bounding box) and the Fig. 4-1 cinder-block
course (heightmap -> safe cells -> automatically seeded IRIS regions with planes)."""
from __future__ import annotations

import numpy as np

from contactmip.geometry import (TerrainOptions, cinderblock_scene, iris, raycast_heightmap,
                                 rectangle, terrain_regions, yaw_obstacles)

from .problem import FootstepProblem, Region
from .robot import CostWeights, RobotParams
from .scenes import START_LEFT, START_RIGHT

BODY = (0.3, 0.7)  # robot bounding box: depth (x) x shoulder width (y), m (our choice, Fig. 2-7)


def narrow_gap(gap_width: float = 0.55, n_steps: int = 16, slices: int = 16) -> FootstepProblem:
    """Fig. 2-8: a wall at x in [1.0, 1.2] with a gap narrower than the robot's shoulders but
    wider than its depth; IRIS regions of the body box's (x, y, yaw) free space, seeded facing
    forward on both sides and turned +-1.3 rad in the gap. Only a sideways pass gets through.
    Drake's default weights: with the Fig. 2-2 script's (goal 100, a trim reward of 100 nominal
    steps squared per unused step) the optimum stops 0.3 m short of the wall."""
    h = 0.5 * gap_width
    walls = [np.array([[1.0, h], [1.2, h], [1.2, 1.5], [1.0, 1.5]]),
             np.array([[1.0, -1.5], [1.2, -1.5], [1.2, -h], [1.0, -h]])]
    obstacles = yaw_obstacles(walls, rectangle(*BODY), -np.pi, np.pi, slices)
    lower, upper = np.array([-0.5, -1.0, -np.pi]), np.array([2.5, 1.0, np.pi])
    seeds = [(0.0, 0.0, 0.0), (1.1, 0.0, 1.3), (1.1, 0.0, -1.3), (2.1, 0.0, 0.0)]
    regions = tuple(Region(res.region.A, res.region.b)
                    for res in (iris(obstacles, np.array(s), (lower, upper)) for s in seeds))
    return FootstepProblem(regions, START_RIGHT, START_LEFT, np.array([2.1, 0.0, 0.0, 0.0]),
                           RobotParams(), CostWeights(), n_steps, name="gap")


def cinderblock_terrain(resolution: float = 0.04, options: TerrainOptions | None = None):
    """Heightmap of the cinder-block course (ray cast from above, with 0.4 m of floor in front
    for the start) and its terrain regions."""
    boxes, lower, upper = cinderblock_scene()
    hm = raycast_heightmap(boxes, lower - [0.4, 0.0], upper, resolution, ground=0.0)
    return terrain_regions(hm, options or TerrainOptions(min_distance=0.07, max_regions=16))


def cinderblocks(n_steps: int = 12, goal=(3.15, 0.0, 0.0, 0.0), start_x: float = 0.4) -> FootstepProblem:
    """Fig. 4-1 pipeline: cinder-block heightmap, safe cells (slope and neighbour step), IRIS
    regions seeded automatically with fitted planes, and a plan across to ``goal``."""
    terrain = cinderblock_terrain()
    regions = tuple(Region(r.A, r.b, r.normal, r.point) for r in terrain.regions)
    shift = np.array([start_x, 0.0, 0.0, 0.0])
    return FootstepProblem(regions, START_RIGHT + shift, START_LEFT + shift, np.asarray(goal, float),
                           RobotParams(), CostWeights.fig22(), n_steps, name="cinderblocks")
