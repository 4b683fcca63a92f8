"""Instance generators of bench.mip, built from the package's own models (no second copy).

- ``cartpole``: the hybrid-MPC MIQP of eq. 5.4 for the cart-pole between walls (contact model of
  ``contactmip.contact``, horizon 20, as in LearningMPC.jl), from x0 = (0, 0, xdot, thetadot)
  with xdot ~ U[-8, 8] m/s, thetadot ~ U[-pi, pi] rad/s; warm start = the cheaper of the LQR and
  zero-input rollouts on the optimiser's own linear model (thesis 5.3.2).
- ``cartpole-frictionless``: the same with frictionless walls (one normal-force pair per wall,
  40 binaries): small enough for Gurobi's pip licence, so it carries the Gurobi ratios.
- ``footstep``: a random stepping-stone MIQCQP (Fig. 2-2 scene, 10 regions, 10 free steps),
  warm-started by the planner's own rounding heuristic.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Instance:
    model: object
    warm_start: object
    meta: dict = field(default_factory=dict)
    compile_time: float = 0.0
    std: object = None


def trajopt_instance(cm, ctrl, x0) -> Instance:
    """Eq. 5.4 from ``x0`` with the cheaper of the LQR and zero-input rollouts as warm start."""
    from contactmip.lvis.trajopt import build_trajopt

    t0 = time.perf_counter()
    P = build_trajopt(cm, x0, lqr_ctrl=ctrl)
    t1 = time.perf_counter()
    name, ws, cost, _ = P.best_warm_start({"lqr": ctrl, "zero": lambda x: np.zeros(cm.nu)})
    return Instance(P.model, ws, {"x0": x0.tolist(), "warm_start": name, "warm_cost": cost,
                                  "model_ms": (t1 - t0) * 1e3,
                                  "warm_start_ms": (time.perf_counter() - t1) * 1e3})


def _cartpole(rng, frictionless: bool) -> Instance:
    from contactmip.contact import CartPoleConfig, cartpole
    from contactmip.contact.lqr import lqr

    key = "frictionless" if frictionless else "friction"
    if key not in _cache:
        cm = cartpole(CartPoleConfig.frictionless() if frictionless else CartPoleConfig())
        _cache[key] = (cm, lqr(cm))
    cm, ctrl = _cache[key]
    return trajopt_instance(cm, ctrl, np.array([0.0, 0.0, rng.uniform(-8, 8), rng.uniform(-np.pi, np.pi)]))


def cartpole_instance(rng) -> Instance:
    return _cartpole(rng, frictionless=False)


def cartpole_frictionless_instance(rng) -> Instance:
    return _cartpole(rng, frictionless=True)


def footstep_instance(rng) -> Instance:
    from contactmip.footsteps.formulation import build_model
    from contactmip.footsteps.heuristic import rounding_start
    from contactmip.footsteps.scenes import random_stepping_stones

    problem = random_stepping_stones(rng, n_regions=10, n_steps=10)
    t0 = time.perf_counter()
    fm = build_model(problem)
    t1 = time.perf_counter()
    start = rounding_start(fm, fm.model.compile())
    return Instance(fm.model, None if start is None else start.x,
                    {"goal": problem.goal.tolist(),
                     "warm_cost": None if start is None else start.objective,
                     "model_ms": (t1 - t0) * 1e3,
                     "warm_start_ms": (time.perf_counter() - t1) * 1e3})


_cache: dict = {}
CLASSES = {"cartpole-frictionless": cartpole_frictionless_instance,
           "cartpole": cartpole_instance,
           "footstep": footstep_instance}
