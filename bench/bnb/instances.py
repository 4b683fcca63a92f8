"""Benchmark instances: the project's cart-pole hybrid MPC MIQPs (``bench.mip.instances``, built
from ``contactmip.contact``: horizon 20, x0 = (0, 0, xdot ~ U[-8, 8], thetadot ~ U[-pi, pi]),
warm start from the cheaper of the LQR and zero-input rollouts), the one-step (horizon-1)
controller MIQP, the humanoid trajectory MIQP (horizon 10, 380 binaries) and random tiny MIQPs for
the brute-force tests."""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from bench.mip.instances import (Instance, cartpole_frictionless_instance, cartpole_instance,
                                 trajopt_instance)
from contactmip.mip import Model

__all__ = ["cartpole_frictionless_instance", "cartpole_instance", "humanoid_instance", "one_step",
           "random_miqp"]


@lru_cache(maxsize=2)
def _contact_model(frictionless: bool):
    from contactmip.contact import CartPoleConfig, cartpole
    from contactmip.contact.lqr import lqr

    cm = cartpole(CartPoleConfig.frictionless() if frictionless else CartPoleConfig())
    return cm, lqr(cm)


@lru_cache(maxsize=1)
def _humanoid_model():
    from contactmip.contact import HumanoidConfig, humanoid
    from contactmip.contact.lqr import lqr

    cm = humanoid(HumanoidConfig())
    return cm, lqr(cm)


def humanoid_instance(rng) -> Instance:
    """The humanoid's MIQP of eq. 5.4 (horizon 10 from its config) from the nominal standing state
    with base lateral velocity ~ U[-1.5, 1.5] m/s and angular velocity ~ U[-pi, pi] rad/s (the box
    of the thesis' 15 x 15 evaluation grid); warm start as for the cart-pole."""
    cm, ctrl = _humanoid_model()
    j = cm.robot.joint_index
    x0 = cm.x_star.copy()
    x0[cm.n + j("base_y")] = rng.uniform(-1.5, 1.5)
    x0[cm.n + j("base_theta")] = rng.uniform(-np.pi, np.pi)
    return trajopt_instance(cm, ctrl, x0)


def draw_state(rng) -> np.ndarray:
    """x0 = (0, 0, xdot, thetadot) as in bench.mip: xdot ~ U[-8, 8], thetadot ~ U[-pi, pi]."""
    return np.array([0.0, 0.0, rng.uniform(-8, 8), rng.uniform(-np.pi, np.pi)])


def one_step(x0, frictionless: bool = False, N: int = 1):
    """The controller's MIQP from ``x0`` (``contactmip.lvis.trajopt.build_trajopt``, horizon
    ``N``): returns the TrajOpt (its ``.model`` and ``.horizon``)."""
    from contactmip.lvis.trajopt import build_trajopt

    cm, ctrl = _contact_model(frictionless)
    return build_trajopt(cm, x0, N=N, lqr_ctrl=ctrl)


def random_miqp(rng, nx=4, nz=6, with_zero_cost=True):
    """A tiny MIQP with a known feasible point: cost on x only (binaries zero-cost, so the
    node bound uses the boxed Z columns), rows G[x; z] <= h and z_i = 1 => a_i.x <= c_i."""
    x0 = rng.uniform(-1, 1, nx)
    z0 = rng.integers(0, 2, nz).astype(float)
    G = rng.normal(size=(3, nx + nz))
    h = G @ np.concatenate([x0, z0]) + rng.uniform(0.0, 0.5, 3)
    a = rng.normal(size=(nz, nx))
    c = np.where(z0 > 0, a @ x0 + rng.uniform(0, 0.3, nz), rng.normal(size=nz))
    L = rng.normal(size=(nx, nx)) + 0.5 * np.eye(nx)
    d = rng.normal(size=nx)
    qz = rng.normal(size=nz) if with_zero_cost else np.zeros(nz)
    m = Model("random")
    x = m.add_vars(nx, lb=-2.0, ub=2.0, name="x")
    z = m.add_vars(nz, kind="binary", name="z")
    from contactmip.mip import vstack
    m.add(G @ vstack([x, z]) <= h, "G")
    m.implies(z, a @ x <= c, name="imp")
    m.add_cost_squares(L @ x + d)
    m.add_cost_linear(qz @ z)
    return m, x, z
