"""Contact models, one-step linear complementarity systems, an LCP simulator and LQR (thesis ch. 5).

``spec`` (contact models from model files: ``load_model(name_or_path)`` takes a shipped name in
``contactmip/data/models`` or a path to a TOML file naming a URDF, read by ``robot`` through
Pinocchio), ``models`` (the cart-pole with walls and the planar humanoid of 5.2.1, built from
their shipped files with ``CartPoleConfig`` / ``HumanoidConfig`` changes), ``model``
(``ContactModel``: limits, contact pairs and the bounds the MIQP uses), ``lcs`` (one time step
linearised at a state, eqs. 5.1-5.3, 5.3.1), ``lcp`` (Lemke's method), ``simulator``
(Stewart-Trinkle time stepping with one LCP per step; ``Trajectory.verify()``), ``horizon`` (a
horizon of eq. 5.4 as MIQP rows, complementarity by big-M, eq. 5.5), ``lqr`` (the LQR baselines
and terminal cost, 5.3.2), ``mujoco_engine`` (MuJoCo as an independent soft-contact plant for
evaluation), ``env`` (a Gymnasium-style ``reset`` / ``step``), ``params`` (environment
parameters that move surfaces, 5.5: ``params.at(model, wall_distance=1.0)``). Model parameters, force and
velocity bounds, ``MujocoOptions`` and the simulator's tolerances may change here alone; the LCS
layout (``slices``, ``pair_names``) and ``Horizon``'s variables are read by lvis.
"""
from .errors import (ContactError, EngineUnavailable, InputLimitError, InvalidStateError,
                     LCPFailure, ModelFileError, ParameterError, PenetrationError,
                     SimulationError, StateBoundsError, URDFError)
from .env import Box, ContactEnv
from .horizon import Horizon, add_horizon, to_vector
from .lcp import LCPResult, lemke
from .lcs import LCS, linearize
from .lqr import LQR, dlqr, lqr, zoh
from .model import ContactModel, ContactPair, ForceBounds
from .models import CartPoleConfig, HumanoidConfig, cartpole, humanoid
from .mujoco_engine import MujocoOptions, MujocoSimulator, mjcf
from .params import Parameter
from .simulator import Simulator, Step, Trajectory
from .spec import load_model

__all__ = [
    "ContactError", "InputLimitError", "InvalidStateError", "LCPFailure", "PenetrationError",
    "SimulationError", "StateBoundsError", "URDFError", "ModelFileError", "load_model",
    "Horizon", "add_horizon", "to_vector",
    "LCPResult", "lemke", "LCS", "linearize", "ContactModel", "ContactPair", "ForceBounds",
    "CartPoleConfig", "HumanoidConfig", "cartpole", "humanoid", "Simulator", "Step",
    "Trajectory", "Box", "ContactEnv", "LQR", "dlqr", "lqr", "zoh", "EngineUnavailable",
    "MujocoOptions", "MujocoSimulator", "mjcf", "Parameter", "ParameterError",
]
