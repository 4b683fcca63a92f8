"""Mixed-integer footstep planning (thesis chapter 2): regions, sin/cos sectors, trims, cones.

``problem`` (safe regions with their planes, eq. 2.1, the current feet and the goal),
``robot`` (reachability circles, yaw and height limits, eqs. 2.3-2.4, and the cost weights,
2.2.4), ``trig`` (piecewise-linear sin and cos, eqs. 2.7-2.8, and the exact check of the
approximate reachable set, Fig. 2-5), ``formulation`` (the MIQCQP of 2.2.4, trims of 2.2.3),
``heuristic`` (a rounding warm start), ``planner`` (``plan_footsteps``, to the 0.1 % gap of 2.3),
``plan`` (``Plan``, an Outcome, and ``verify_plan`` with exact sin and cos), ``receding``
(receding-horizon replanning, 2.2.5), ``scenes`` and ``terrain_scenes`` (Figs. 2-1, 2-2, 2-6,
2-8, 4-1). Robot parameters, weights, ``FormulationOptions`` and scenes may change here alone;
``terrain_scenes`` reads geometry's ``iris`` and terrain regions, and the planner solves through
``contactmip.mip.solve``.

    from contactmip.footsteps import plan_footsteps, random_stepping_stones
    problem = random_stepping_stones(np.random.default_rng(0))     # Fig. 2-2
    plan = plan_footsteps(problem, gap=1e-3)                         # MIQCQP of thesis 2.2.4
    assert plan.verify().ok                                          # exact sin/cos re-check
"""
from .errors import FootstepInfeasible, FootstepProblemError, FootstepSolveError
from .formulation import FootstepModel, FormulationOptions, build_model
from .plan import Footstep, Plan, verify_plan
from .planner import plan_footsteps
from .problem import FootstepProblem, Region
from .robot import CostWeights, RobotParams
from .scenes import random_stepping_stones
from .trig import check_reachability_approximation

__all__ = ["CostWeights", "Footstep", "FootstepInfeasible", "FootstepModel", "FootstepProblem",
           "FootstepProblemError", "FootstepSolveError", "FormulationOptions", "Plan", "Region",
           "RobotParams", "build_model", "check_reachability_approximation", "plan_footsteps",
           "random_stepping_stones", "verify_plan"]
