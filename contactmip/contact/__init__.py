"""Contact models, one-step linear complementarity systems, an LCP simulator and LQR (thesis ch. 5).

Public API (the LVIS pipeline and the benchmarks use these):

- ``cartpole(CartPoleConfig())``, ``humanoid(HumanoidConfig())`` -> :class:`ContactModel`:
  URDF (``contactmip/data/urdf``) + Pinocchio, with the original's parameters (thesis 5.2.1).
- ``model.lcs(x_lin, dt)`` -> :class:`LCS`: one time step linearised at ``x_lin`` (eqs. 5.1-5.3),
  as matrices of the dynamics rows and of the complementarity gaps.
- ``add_horizon(mip_model, lcs, x0, N, contact_model=model)`` -> :class:`Horizon` with Vars
  ``x (N+1, nx)`` (``x[0]`` fixed), ``u (N, nu)``, forces ``w (N, nf)``, binaries ``z (N, nf)``;
  ``horizon.assignment(traj)`` (every variable) and ``horizon.binary_assignment(traj)``.
- ``lemke(M, q)`` -> :class:`LCPResult` or :class:`LCPFailure`.
- ``Simulator(model, dt, relinearize=False | True)``: ``step(x, u)``, ``rollout(x0, controller,
  steps)`` -> :class:`Trajectory` (states, inputs, forces, gaps, modes; ``verify()``), or
  :class:`SimulationError` at the first state it cannot trust.
- ``MujocoSimulator(model, MujocoOptions())``: the same ``step(x, u)`` in MuJoCo, an independent
  soft-contact engine for evaluation (MJCF written from the same URDF by ``mjcf(model)``).
- ``ContactEnv``: ``reset()`` / ``step(u)`` in the Gymnasium style.
- ``lqr(model, dt)`` -> :class:`LQR` (cart-pole: about upright, ZOH; humanoid: in the nullspace
  of the foot contacts, Mason et al. 2016); ``LQR.S`` is the terminal cost-to-go matrix.
"""
from .errors import (ContactError, EngineUnavailable, InputLimitError, InvalidStateError,
                     LCPFailure, PenetrationError, SimulationError, StateBoundsError, URDFError)
from .env import Box, ContactEnv
from .horizon import Horizon, add_horizon, to_vector
from .lcp import LCPResult, lemke
from .lcs import LCS, linearize
from .lqr import LQR, dlqr, lqr, zoh
from .model import ContactModel, ContactPair, ForceBounds
from .models import CartPoleConfig, HumanoidConfig, cartpole, humanoid
from .mujoco_engine import MujocoOptions, MujocoSimulator, mjcf
from .simulator import Simulator, Step, Trajectory

__all__ = [
    "ContactError", "InputLimitError", "InvalidStateError", "LCPFailure", "PenetrationError",
    "SimulationError", "StateBoundsError", "URDFError", "Horizon", "add_horizon", "to_vector",
    "LCPResult", "lemke", "LCS", "linearize", "ContactModel", "ContactPair", "ForceBounds",
    "CartPoleConfig", "HumanoidConfig", "cartpole", "humanoid", "Simulator", "Step",
    "Trajectory", "Box", "ContactEnv", "LQR", "dlqr", "lqr", "zoh", "EngineUnavailable",
    "MujocoOptions", "MujocoSimulator", "mjcf",
]
