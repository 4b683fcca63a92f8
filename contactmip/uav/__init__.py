"""Mixed-integer UAV trajectories: piecewise polynomials provably inside convex safe regions for
all time (thesis chapter 3).

``basis`` (shifted Legendre and monomial bases, eq. 3.3), ``space`` (boundary and continuity
rows, eq. 3.21, face polynomials, eq. 3.9, the cost, eqs. 3.18-3.19), ``sos`` (nonnegativity on
[0, 1] as sums of squares, eqs. 3.9-3.17), ``formulation`` (``PlannerOptions`` and ``plan``: the
region-assignment problem of 3.2.6, eqs. 3.20-3.24), ``cuts`` (the same problem by sampled-time
cuts, our addition), ``faces`` (the obstacle-face baseline of 3.2.7, eq. 3.25), ``convex`` and
``smooth`` (the assignment fixed: one SDP, and the degree-5 min-snap re-solve of 3.2.5),
``trajectory`` (``PiecewisePolynomial`` and ``UAVResult``, an Outcome whose ``verify()`` is
exact for all time, 3.1.2), ``flatness`` (quadrotor states from the flat outputs, 3.1.1),
``scenes`` (Figs. 3-4 to 3-8, regions from geometry's IRIS), ``world`` (a user's world from a JSON
file: ``load_world``), ``planfile`` (a plan as JSON and a sampled CSV; ``load_plan`` reads it back). ``PlannerOptions``, bases and scenes
may change here alone; regions are geometry ``Polytope``s and every solve goes through
``contactmip.mip``.

    from contactmip.uav import scenes, plan, PlannerOptions, smooth, flat_state
    scene = scenes.simple(); regions = scene.grow_regions()
    result = plan(regions, scene.boundary, PlannerOptions(degree=3))
    result.verify().ok                      # exact: roots of every face polynomial's derivative
    snap = smooth(result)                   # degree 5, assignment fixed, Clarabel SDP
    state = flat_state(snap.trajectory, snap.trajectory.sample()[0])
    save_plan(result, "plan.json"); load_plan("plan.json").verify().ok   # the same exact check
"""
from .basis import Basis
from .convex import solve_fixed
from .errors import (DisconnectedRegionsError, InfeasiblePlanError, PlanFileError,
                     StartOutsideRegionsError, UAVError, WorldFileError)
from .faces import plan_faces
from .flatness import FlatState, QuadrotorParams, flat_state
from .formulation import PlannerOptions, plan
from .planfile import load_plan, plan_to_dict, save_plan, write_samples
from .smooth import smooth
from .trajectory import BoundaryConditions, PiecewisePolynomial, UAVResult
from .world import UAVWorld, load_world

__all__ = ["Basis", "BoundaryConditions", "DisconnectedRegionsError", "FlatState",
           "InfeasiblePlanError", "PiecewisePolynomial", "PlanFileError", "PlannerOptions",
           "QuadrotorParams", "StartOutsideRegionsError", "UAVError", "UAVResult", "UAVWorld",
           "WorldFileError", "flat_state", "load_plan", "load_world", "plan", "plan_faces",
           "plan_to_dict", "save_plan", "smooth", "solve_fixed", "write_samples"]
