"""Mixed-integer UAV trajectories: piecewise polynomials provably inside convex safe regions for
all time (thesis chapter 3).

    from contactmip.uav import scenes, plan, PlannerOptions, smooth, flat_state
    scene = scenes.simple(); regions = scene.grow_regions()
    result = plan(regions, scene.boundary, PlannerOptions(degree=3))
    result.verify().ok                      # exact: roots of every face polynomial's derivative
    snap = smooth(result)                   # degree 5, assignment fixed, Clarabel SDP
    state = flat_state(snap.trajectory, snap.trajectory.sample()[0])
"""
from .basis import Basis
from .convex import solve_fixed
from .errors import DisconnectedRegionsError, InfeasiblePlanError, StartOutsideRegionsError, UAVError
from .faces import plan_faces
from .flatness import FlatState, QuadrotorParams, flat_state
from .formulation import PlannerOptions, plan
from .smooth import smooth
from .trajectory import BoundaryConditions, PiecewisePolynomial, UAVResult

__all__ = ["Basis", "BoundaryConditions", "DisconnectedRegionsError", "FlatState",
           "InfeasiblePlanError", "PiecewisePolynomial", "PlannerOptions", "QuadrotorParams",
           "StartOutsideRegionsError", "UAVError", "UAVResult", "flat_state",
           "plan", "plan_faces", "smooth", "solve_fixed"]
