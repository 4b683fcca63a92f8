"""Built-in scenes: Fig. 2-2 random stepping stones, Fig. 2-1 detour, Fig. 2-6 pedestals.

Random generators are passed in; every scene is a :class:`FootstepProblem`.
"""
from __future__ import annotations

import numpy as np

from .errors import FootstepProblemError
from .problem import FootstepProblem, Region
from .robot import CostWeights, RobotParams

START_RIGHT = np.array([0.0, -0.15, 0.0, 0.0])
START_LEFT = np.array([0.0, 0.15, 0.0, 0.0])


def square(centre, side: float, z: float = 0.0) -> Region:
    """A square stone of the given side centred at (x, y), flat at height z."""
    c = np.asarray(centre, dtype=float)
    h = 0.5 * side
    return Region.box(c - h, c + h, z=z)


def random_stepping_stones(rng: np.random.Generator, n_regions: int = 10, n_steps: int = 12,
                           side: float = 0.6, lower=(0.0, -0.2), upper=(2.0, 2.2),
                           robot: RobotParams | None = None,
                           weights: CostWeights | None = None) -> FootstepProblem:
    """Fig. 2-2 (Drake testMISOCP.m): one square under the start right foot (0, -0.15), the
    others uniform in [lower, upper]; goal centre uniform in [0, 2]^2 with yaw uniform in
    [-pi/2, pi/2]; Fig. 2-2 weights."""
    if n_regions < 1:
        raise FootstepProblemError("random_stepping_stones needs n_regions >= 1")
    centres = [START_RIGHT[:2]]
    centres += list(rng.uniform(lower, upper, size=(n_regions - 1, 2)))
    goal_xy = rng.uniform(0.0, 2.0, size=2)
    goal_yaw = rng.uniform(-np.pi / 2, np.pi / 2)
    return FootstepProblem(tuple(square(c, side) for c in centres), START_RIGHT, START_LEFT,
                           np.array([goal_xy[0], goal_xy[1], 0.0, goal_yaw]),
                           robot or RobotParams(), weights or CostWeights.fig22(), n_steps,
                           name="random")


def detour_stones(with_middle: bool = True, n_steps: int = 10) -> FootstepProblem:
    """Fig. 2-1: a start and a goal stone too far apart for one stride; a middle stone makes
    the direct route, two side stones (regions 1 and 2) a longer detour."""
    regions = [square([0.0, 0.0], 0.5), square([0.45, 0.65], 0.5), square([0.95, 0.65], 0.5),
               square([1.4, 0.0], 0.5)]
    if with_middle:
        regions.append(square([0.7, 0.0], 0.4))
    return FootstepProblem(tuple(regions), START_RIGHT, START_LEFT, np.array([1.4, 0.0, 0.0, 0.0]),
                           RobotParams(), CostWeights.fig22(), n_steps,
                           name="detour" if not with_middle else "stones")


FOOT_MARGIN = 0.12
PEDESTAL_HEIGHTS = {"low": 0.2, "high": 0.5, "climb": 0.6}


def pedestal(kind: str = "low", n_steps: int = 14, robot: RobotParams | None = None) -> FootstepProblem:
    """Fig. 2-6: a centre pedestal between the robot and its goal.

    ``low`` (0.2 m, under the 0.25 m step limit): mounting it is the short way; ``high``
    (0.5 m, twice the step limit): the robot walks around it; ``climb`` (0.6 m, goal on top):
    it climbs two intermediate platforms (0.2, 0.4 m) to reach the third.
    """
    if kind not in PEDESTAL_HEIGHTS:
        raise FootstepProblemError(f"pedestal kind must be one of {sorted(PEDESTAL_HEIGHTS)}")
    h = PEDESTAL_HEIGHTS[kind]
    robot = robot or RobotParams()
    if kind == "climb":
        regions = (Region.box([-0.5, -0.6], [0.5, 0.6]), Region.box([0.5, -0.6], [0.9, 0.6], z=0.2),
                   Region.box([0.9, -0.6], [1.3, 0.6], z=0.4), Region.box([1.3, -0.6], [1.9, 0.6], z=h))
        goal = np.array([1.6, 0.0, h, 0.0])
    else:
        m = FOOT_MARGIN  # regions keep a foot's half-length from the pedestal's edges
        lo, hi = np.array([0.8, -0.3]), np.array([1.4, 0.3])
        regions = (Region.box([-0.5, -1.2], [lo[0] - m, 1.2]), Region.box([hi[0] + m, -1.2], [2.7, 1.2]),
                   Region.box([lo[0] - m, hi[1] + m], [hi[0] + m, 1.2]),
                   Region.box([lo[0] - m, -1.2], [hi[0] + m, lo[1] - m]),
                   Region.box(lo + m, hi - m, z=h))
        goal = np.array([2.2, 0.0, 0.0, 0.0])
    return FootstepProblem(regions, START_RIGHT, START_LEFT, goal, robot, CostWeights.fig22(),
                           n_steps, name=f"pedestal-{kind}")
