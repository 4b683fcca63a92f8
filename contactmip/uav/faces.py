"""The obstacle-face baseline of thesis 3.2.7 (Bellingham, Mellinger): no convex segmentation;
for every obstacle o and piece j, binaries H_o[f, j] pick one face f of o that the whole piece
lies beyond (eq. 3.25), through the same SOS conditions; the domain box holds every piece.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..geometry import Polytope
from ..mip import Model, Var, solve
from .convex import solve_fixed_with
from .errors import InfeasiblePlanError, StartOutsideRegionsError, UAVError
from .cuts import Containment, loop_message, solve_by_cuts
from .formulation import PlannerOptions, asked_settings, bounds_note, coefficient_bounds
from .sos import add_nonnegative
from .trajectory import BoundaryConditions, UAVResult


def grow(obstacles, radius: float) -> list[Polytope]:
    """Obstacles as H-polytopes with every face pushed out by the robot radius."""
    out = []
    for i, ob in enumerate(obstacles):
        P = ob if isinstance(ob, Polytope) else Polytope.from_vertices(np.asarray(ob, float))
        out.append(Polytope(P.A, P.b + radius))
    return out


def check_endpoints(grown: list[Polytope], domain: Polytope, bc: BoundaryConditions) -> None:
    for what, p in (("start", bc.start), ("goal", bc.goal)):
        if not domain.contains(p):
            raise StartOutsideRegionsError(f"{what} {p.tolist()} is outside the domain (after "
                                           f"the robot radius)")
        hit = [o for o, P in enumerate(grown) if P.violation(p)[0] < 0]
        if hit:
            raise StartOutsideRegionsError(f"{what} {p.tolist()} lies inside obstacle(s) {hit} "
                                           f"(grown by the robot radius)")


def face_model(grown: list[Polytope], domain: Polytope, bc: BoundaryConditions,
               options: PlannerOptions, implied: bool):
    """What both methods share: coefficients C (within the domain's implied coefficient bounds
    when ``implied``, else +-coefficient_bound), binaries H_o with one face per obstacle and
    piece (eq. 3.25), boundary and continuity rows, the cost; returns (model, C, [H_o], space)."""
    space = options.space(bc.dim)
    N, B = options.pieces, options.coefficient_bound
    m = Model("uav-faces", problem_class="uav")
    lo, hi = coefficient_bounds(space, [domain], B) if implied else (-B, B)
    C = m.add_vars(space.nvar, lb=lo, ub=hi, name="C")
    E, rhs = space.equality_rows(bc, options.smoothness)
    m.add(E @ C == rhs, "boundary")
    Hs = []
    for o, P in enumerate(grown):
        Ho = m.add_vars((P.n_faces, N), kind="binary", name=f"H{o}")
        m.exactly_one(Ho, axis=0, name=f"one_face{o}")                   # eq. 3.25
        Hs.append(Ho)
    F, w = space.cost_squares(options.order, options.cost_weight)
    m.add_cost_squares(F @ C, w)
    return m, C, Hs, space


def build_faces(grown: list[Polytope], domain: Polytope, bc: BoundaryConditions,
                options: PlannerOptions):
    """Model of thesis 3.2.7 with big-M implications; returns (model, C, [H_o], space)."""
    m, C, Hs, space = face_model(grown, domain, bc, options, implied=False)
    N, d = options.pieces, options.degree
    M, c = space.face_rows(np.arange(N), domain.A, domain.b)
    add_nonnegative(m, M @ C + c, d, None, options.multiplier_bound, "domain")
    rows, consts, z = [], [], []
    for P, Ho in zip(grown, Hs):
        Mo, co = space.face_rows(np.arange(N), -P.A, -P.b)                # a'P - b >= 0
        rows.append(Mo)
        consts.append(co)
        z.append(Ho.idx.T.reshape(-1))              # order (piece, face)
    if grown:
        Q = sp.vstack(rows, format="csr") @ C + np.concatenate(consts)
        add_nonnegative(m, Q, d, Var(np.concatenate(z)), options.multiplier_bound,
                        "beyond_face")
    return m, C, Hs, space


def plan_faces(obstacles, lower, upper, boundary: BoundaryConditions,
               options: PlannerOptions = PlannerOptions()) -> UAVResult:
    """Plan without convex segmentation (thesis 3.2.7, Fig. 3-5 b): obstacles are vertex arrays
    or Polytopes, the domain the box [lower, upper]. ``options.method``: "cuts" (default)
    solves this formulation by sampled-time cuts (module ``cuts``), "sos" as the thesis'
    MISOCP (SCIP)."""
    if options.disjunction != "bigm" and options.disjunction != "hull":
        raise UAVError(f"unknown disjunction {options.disjunction!r}")
    t0 = time.perf_counter()
    options = options.for_world((lower, upper))
    grown = grow(obstacles, options.radius)
    domain = Polytope.from_box(lower, upper)
    domain = Polytope(domain.A, domain.b - options.radius)
    check_endpoints(grown, domain, boundary)
    if options.method == "cuts":
        return plan_faces_by_cuts(grown, domain, boundary, options, t0)
    if options.method != "sos":
        raise UAVError(f"method must be 'cuts' or 'sos', not {options.method!r}")
    m, C, Hs, space = build_faces(grown, domain, boundary, options)
    res = solve(m, options.solver_for("sos", "faces"), time_limit=options.time_limit, gap=options.gap,
                settings=options.solver_settings)
    if res.status == "infeasible":
        raise InfeasiblePlanError(f"no trajectory of {options.pieces} degree-{options.degree} "
                                  f"pieces avoids these {len(grown)} obstacles"
                                  f"{bounds_note(options)}: {res.message}")
    stats = {"check": None, "solve_time": res.time}
    none = np.full(options.pieces, -1)
    common = dict(assignment=none, regions=[], boundary=boundary, continuity=options.smoothness,
                  status=res.status, nodes=res.nodes, message=res.message, formulation="faces",
                  obstacles=grown, domain=domain,
                  settings=asked_settings(options, res.backend, "sos"), stats=stats)
    if not res.has_solution:
        return UAVResult(trajectory=None, bound=res.bound, time=time.perf_counter() - t0, **common)
    stats["check"] = res.check(1e-5).ok
    stats["incumbent_objective"] = res.objective
    chosen = np.array([np.argmax(np.round(res.value(H)), axis=0) for H in Hs],
                      dtype=int).reshape(len(Hs), options.pieces)
    traj, objective = space.trajectory(res.value(C)), res.objective
    if options.polish:
        cons = []
        for j in range(options.pieces):
            A = np.vstack([domain.A] + [-P.A[[chosen[o, j]]] for o, P in enumerate(grown)])
            b = np.concatenate([domain.b] + [-P.b[[chosen[o, j]]] for o, P in enumerate(grown)])
            cons.append((j, A, b))
        sol = solve_fixed_with(options, space, boundary, cons)
        if sol.status == "optimal" and sol.objective <= objective * (1 + 1e-6) + 1e-9:
            traj, objective = sol.trajectory, sol.objective
            stats["polished"] = True
    return UAVResult(trajectory=traj, objective=objective, bound=min(res.bound, objective),
                     time=time.perf_counter() - t0, faces=chosen, **common)


def plan_faces_by_cuts(grown, domain, boundary, options, t0) -> UAVResult:
    """``plan_faces`` with ``method="cuts"``: the domain and every face's "beyond" condition
    (a'P_j(t) >= b for all t, implied by H_o[f, j]) as Containments of the cut loop; the
    coefficients take the domain box's implied bounds (every piece stays in it)."""
    m, C, Hs, space = face_model(grown, domain, boundary, options, implied=options.implied)
    N = options.pieces
    items = [Containment(("domain", j), j, domain.A, domain.b) for j in range(N)]
    for o, (P, Ho) in enumerate(zip(grown, Hs)):
        for f in range(P.n_faces):
            A, b = -P.A[[f]], -P.b[[f]]            # one array per face, shared by the pieces
            items += [Containment(("face", o, f, j), j, A, b, int(Ho.idx[f, j]))
                      for j in range(N)]
    Z = Var(np.concatenate([H.idx.reshape(-1) for H in Hs]) if Hs else np.zeros(0, dtype=int))
    deadline = None if options.time_limit is None else t0 + options.time_limit
    backend = options.solver_for("cuts", "faces")
    act, sol, bound, status, nodes, log = solve_by_cuts(
        m, C, Z, space, boundary, items, options, backend, None, deadline,
        f"avoids these {len(grown)} obstacles{bounds_note(options)}")
    none = np.full(N, -1)
    common = dict(assignment=none, regions=[], boundary=boundary, continuity=options.smoothness,
                  status=status, nodes=nodes, message=loop_message(log, status, "crossed a face"),
                  formulation="faces", obstacles=grown, domain=domain,
                  settings=asked_settings(options, backend, "cuts"), stats={"rounds": log})
    if sol is None:
        return UAVResult(trajectory=None, bound=bound, time=time.perf_counter() - t0, **common)
    chosen = np.full((len(grown), N), -1)
    for k in act:
        if items[k].key[0] == "face":
            _, o, f, j = items[k].key
            chosen[o, j] = f
    return UAVResult(trajectory=sol.trajectory, objective=sol.objective,
                     bound=min(bound, sol.objective), time=time.perf_counter() - t0,
                     faces=chosen, **common)
