"""Mixed-integer footstep planning (thesis chapter 2): regions, sin/cos sectors, trims, cones.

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
