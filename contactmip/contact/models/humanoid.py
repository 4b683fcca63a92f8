"""Planar humanoid "Box Atlas" (thesis 5.2.1, Fig. 5-1): 22 states, 11 inputs.

Planar floating base ``[y, z, theta]``; two arms and two legs, each a revolute then a prismatic
joint with position limits; a floor (z = 0) and a wall (y = +1), mu = 1. The three base inputs
exist (11 inputs, as in the thesis and the original) but their effort limits are zero.
Parameters are those of LearningMPC.jl's Box Atlas (``boxatlas.jl``), read from
``humanoid.urdf``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import URDFError
from ..model import ContactModel, ContactPair, ForceBounds
from ..robot import Robot, urdf_path

POINTS = ("l_hand", "r_hand", "l_foot", "r_foot")
# the original's pairs: left hand-wall, both feet-floor, left foot-wall
ORIGINAL_PAIRS = (("l_hand", "wall"), ("r_foot", "floor"), ("l_foot", "floor"), ("l_foot", "wall"))
CONTACT_SETS = {
    "original": ORIGINAL_PAIRS,
    "all": tuple((p, s) for p in POINTS for s in ("floor", "wall")),
}
LIMBS = ("l_arm", "r_arm", "l_leg", "r_leg")


@dataclass(frozen=True)
class HumanoidConfig:
    """Defaults are the original code's numbers (LearningMPC.jl ``boxatlas.jl``)."""

    urdf: str = "humanoid.urdf"
    contacts: str = "original"  # or "all": every limb against floor and wall
    base_limits: bool = True  # base limits +-10 as complementarity pairs, as the original did
    dt: float = 0.05
    horizon: int = 10
    base_q_weight: tuple[float, float, float] = (1.0, 100.0, 800.0)
    limb_q_weight: float = 0.5
    leg_rotation_weight: float = 0.1
    v_weight: float = 0.5
    base_v_weight: tuple[float, float, float] = (20.0, 20.0, 50.0)
    r: float = 1e-5
    # MIQP velocity bounds, base [m/s, m/s, rad/s] and limbs (original 1000 and 100; ours:
    # 20-30 % above the warm starts' peaks over the evaluation grid, docs/tuning.md)
    base_v_max: tuple[float, float, float] = (6.0, 3.0, 14.0)
    limb_v_max: float = 20.0
    forces: ForceBounds = field(default_factory=ForceBounds)
    nominal_base: tuple[float, float, float] = (0.0, 0.82, 0.0)
    nominal_leg_extension: float = 0.82
    nominal_arm: tuple[float, float] = (0.2, 0.7)  # rotation [rad], extension [m]


def humanoid(config: HumanoidConfig = HumanoidConfig()) -> ContactModel:
    """The planar humanoid as a :class:`ContactModel`, nominal standing posture as ``x_star``."""
    if config.contacts not in CONTACT_SETS:
        raise URDFError(f"humanoid contacts must be one of {sorted(CONTACT_SETS)}, "
                        f"not {config.contacts!r}")
    robot = Robot(urdf_path(config.urdf))
    n, j = robot.n, robot.joint_index
    base = [j("base_y"), j("base_z"), j("base_theta")]
    q = np.zeros(n)
    q[base] = config.nominal_base
    for leg in ("l_leg", "r_leg"):
        q[j(f"{leg}_extension")] = config.nominal_leg_extension
    for arm in ("l_arm", "r_arm"):
        q[j(f"{arm}_rotation")], q[j(f"{arm}_extension")] = config.nominal_arm
    qw = np.full(n, config.limb_q_weight)
    qw[base] = config.base_q_weight
    for leg in ("l_leg", "r_leg"):
        qw[j(f"{leg}_rotation")] = config.leg_rotation_weight
    vw = np.full(n, config.v_weight)
    vw[base] = config.base_v_weight
    v_max = np.full(n, config.limb_v_max)
    v_max[base] = config.base_v_max
    effort = np.array(robot.model.effortLimit)
    limited = np.arange(n) if config.base_limits else np.setdiff1d(np.arange(n), base)
    contacts = [ContactPair(p, robot.surfaces[s]) for p, s in CONTACT_SETS[config.contacts]]
    return ContactModel(
        name="humanoid", robot=robot, contacts=contacts, limited=limited, B=np.eye(n),
        u_lo=-effort, u_hi=effort, v_max=v_max, x_star=np.concatenate([q, np.zeros(n)]),
        u_star=np.zeros(n), dt=config.dt, horizon=config.horizon,
        Q=np.diag(np.concatenate([qw, vw])), R=config.r * np.eye(n),
        input_names=[f"tau[{name}]" for name in robot.joint_names], forces=config.forces,
        lqr_contacts=("l_foot", "r_foot"), config=config)
