"""Post-processing of thesis 3.2.5: with the region (or face) assignment of a mixed-integer
solution fixed, re-solve with degree-5 pieces minimising squared snap (eq. 3.18) — a single
convex SDP (SOS Gram matrices of size 3), solved with Clarabel.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry import GeometryError
from ..geometry.batch import bounding_box
from .basis import Basis
from .convex import solve_fixed
from .errors import InfeasiblePlanError, UAVError
from .formulation import world_bound
from .space import TrajectorySpace, default_cost_order
from .trajectory import UAVResult


def fixed_constraints(result: UAVResult) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Per piece, the polytope it must stay in: its region, or (faces) the domain and the
    chosen face of every obstacle."""
    if result.formulation == "regions":
        return [(j, result.regions[r].A, result.regions[r].b)
                for j, r in enumerate(result.assignment)]
    faces = np.zeros((0, 0), dtype=int) if result.faces is None else np.asarray(result.faces)
    if faces.size == 0 and result.obstacles:
        raise UAVError("the face assignment of this result is unknown")
    out = []
    for j in range(result.trajectory.n_pieces):
        A = np.vstack([result.domain.A] + [-P.A[[faces[o, j]]] for o, P in enumerate(result.obstacles)])
        b = np.concatenate([result.domain.b] + [-P.b[[faces[o, j]]] for o, P in enumerate(result.obstacles)])
        out.append((j, A, b))
    return out


def smooth(result: UAVResult, degree: int = 5, continuity: int | None = None,
           cost_weight: float = 0.01, coefficient_bound: float | None = None,
           multiplier_bound: float | None = None, basis: str | None = None) -> UAVResult:
    """Degree-``degree`` min-snap trajectory with ``result``'s assignment fixed (thesis 3.2.5).

    continuity: derivatives kept continuous between pieces. None: through jerk (3), so that the
    body rates from differential flatness are continuous; if that program is infeasible, through
    acceleration (2, eq. 3.21). Note that with 2 a degree-3 solution is itself feasible with zero
    snap, so the re-solve only smooths when jerk must be continuous. The order used is in
    ``result.continuity``. Bounds left None are the planner's for the result's world
    (``formulation.world_bound``).
    """
    if result.trajectory is None:
        raise UAVError(f"nothing to smooth: the result has no trajectory ({result.status})")
    if degree < 4:
        raise UAVError(f"the snap re-solve needs degree >= 4, got {degree}")
    old = result.trajectory
    polys = result.regions or ([result.domain] if result.domain is not None else [])
    try:
        box = bounding_box(polys) if polys else None
    except GeometryError:
        box = None
    coefficient_bound = coefficient_bound or world_bound(box)
    multiplier_bound = multiplier_bound or world_bound(box)
    space = TrajectorySpace(Basis(basis or old.basis.kind, degree), old.n_pieces, old.dim,
                            old.durations)
    cons = fixed_constraints(result)
    tries = [continuity] if continuity is not None else [min(degree - 1, 3), 2]
    sol = None
    for c in tries:
        sol = solve_fixed(space, result.boundary, cons, c, default_cost_order(degree),
                          cost_weight, coefficient_bound, multiplier_bound)
        if sol.status == "optimal":
            break
    if sol.status != "optimal":
        raise InfeasiblePlanError(f"degree-{degree} re-solve with the assignment fixed: "
                                  f"{sol.status} ({sol.message})")
    return replace(result, trajectory=sol.trajectory, continuity=c, status="optimal",
                   objective=sol.objective, bound=sol.objective, time=sol.time, nodes=0,
                   message=f"convex re-solve, degree {degree}, continuity {c}",
                   settings={**result.settings, "smoothed_from_degree": old.degree,
                             "degree": degree, "continuity": c}, stats={})
