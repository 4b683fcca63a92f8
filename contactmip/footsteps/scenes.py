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
