"""Cart-pole between two walls (thesis 5.2.1, Fig. 5-2): 4 states, 1 input, 7 contact modes.

State ``[x, theta, xdot, thetadot]`` with theta = 0 upright; the only contacts are the pole tip
against the two walls (x = -+1.5, mu = 0.5); the cart force is the input (|u| <= 20 N).
Parameters are those of LearningMPC.jl's cart-pole with walls, read from ``cartpole.urdf``.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..model import ContactModel, ContactPair, ForceBounds
from ..robot import Robot, urdf_path


@dataclass(frozen=True)
class CartPoleConfig:
    """Defaults are the original code's numbers; :meth:`thesis` gives the thesis-text variant."""

    urdf: str = "cartpole.urdf"
    dt: float = 0.025  # s, MPC step of the original
    horizon: int = 20  # MPC horizon N of the original
    Q: tuple[float, ...] = (10.0, 100.0, 1.0, 10.0)  # code; the thesis prints (10, 100, 0.1, 0.1)
    R: tuple[float, ...] = (0.1,)
    # MIQP velocity bounds [m/s, rad/s] (original 50; ours: about 20 % above the warm starts'
    # peaks over the evaluation grid, docs/tuning.md; Horizon.assignment reports one beyond them)
    v_max: tuple[float, float] = (20.0, 25.0)
    forces: ForceBounds = field(default_factory=ForceBounds)
    mu: float | None = None  # wall friction; None keeps the URDF's 0.5

    @classmethod
    def thesis(cls, **kw) -> "CartPoleConfig":
        """The cost printed in the thesis, Q = diag(10, 100, 0.1, 0.1)."""
        return replace(cls(**kw), Q=(10.0, 100.0, 0.1, 0.1))

    @classmethod
    def frictionless(cls, **kw) -> "CartPoleConfig":
        """Frictionless walls: one complementarity pair per wall and step (40 binaries at N =
        20), the hybrid-MPC benchmark variant small enough for Gurobi's size-limited licence."""
        return replace(cls(**kw), mu=0.0)


def cartpole(config: CartPoleConfig = CartPoleConfig()) -> ContactModel:
    """The cart-pole with walls as a :class:`ContactModel` (no joint-limit pairs: 7 modes)."""
    robot = Robot(urdf_path(config.urdf))
    cart = robot.joint_index("cart_slide")
    B = np.zeros((robot.n, 1))
    B[cart, 0] = 1.0
    effort = np.array(robot.model.effortLimit)[[cart]]
    walls = [robot.surfaces[s] for s in ("left_wall", "right_wall")]
    if config.mu is not None:
        walls = [replace(w, mu=float(config.mu)) for w in walls]
    contacts = [ContactPair("pole_tip", w) for w in walls]
    return ContactModel(
        name="cartpole", robot=robot, contacts=contacts, limited=np.zeros(0, dtype=int), B=B,
        u_lo=-effort, u_hi=effort, v_max=np.array(config.v_max, float),
        x_star=np.zeros(2 * robot.n), u_star=np.zeros(1), dt=config.dt, horizon=config.horizon,
        Q=np.diag(config.Q), R=np.diag(config.R), input_names=["cart force"],
        forces=config.forces, config=config)
