"""The mixed-integer trajectory problem over convex safe regions (thesis 3.2.2-3.2.6,
eqs. 3.20-3.24): binaries H[r, j] assign piece j to region r; H[r, j] => P_j(t) in G_r for all
t in [0, 1] through SOS conditions; sum_r H[r, j] = 1; squared-derivative cost.
"""
from __future__ import annotations

from collections import deque
import math
import time
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from ..geometry import GeometryError, Polytope, UnboundedPolytopeError
from ..geometry.batch import bounding_box, overlap_graph, overlaps_and_box
from ..mip import Model, Var, solve
from .basis import Basis
from .convex import solve_fixed_with
from .cuts import Containment, loop_message, polish as cut_polish, solve_by_cuts
from .errors import DisconnectedRegionsError, InfeasiblePlanError, StartOutsideRegionsError, UAVError
from .sos import add_nonnegative
from .space import TrajectorySpace, default_continuity, default_cost_order
from .trajectory import BoundaryConditions, UAVResult


@dataclass(frozen=True)
class PlannerOptions:
    """Options of ``plan`` and ``plan_faces``; defaults are Drake's ``MISOSTrajectoryProblem.m``
    unless marked "ours" (the measurements behind them: docs/tuning.md, "uav planner").

    degree: 1 (MIQP, eq. 3.12) or 3 (MISOCP, eqs. 3.15-3.17; the original default); 2 also works.
    pieces: number of polynomial pieces (original 6).
    basis: "legendre" (shifted Legendre on [0, 1], original) or "monomial".
    duration: seconds per piece when scaled afterwards (original dt = 0.5), or one per piece.
    coefficient_bound: |basis coefficients| <= this (finite big-M); None = ``world_bound``.
    multiplier_bound: |SOS Gram entries| <= this; None = ``world_bound`` (original 100).
    radius: robot radius, subtracted from every (unit-row) b of every region.
    cost_weight: 0.01 (original) times sum_j int_0^1 ||P_j^(cost_order)||^2 dt (eqs. 3.18-3.19).
    cost_order: None = velocity / jerk / snap for degree 1 / 3 / >= 4.
    continuity: None = position, velocity, acceleration as far as the degree allows (eq. 3.21).
    gap: relative gap passed to contactmip.mip.solve (original 1 %).
    time_limit: seconds for the whole call, None = no limit.
    backend: None = "bnb" for MIQPs (degree 1 or method "cuts"), SCIP for cones and faces (ours).
    settings: back-end settings; None = the back-end's preset for problem class "uav".
    disjunction: "bigm" (the thesis, 3.2.2) or "hull" (convex-hull form, ours); see ``build``.
    implied: add the bounds and rows every plan satisfies anyway (ours; see ``assignment_model``).
    warm_start_tries: splits of the shortest region chain tried as a start; None = by back-end.
    polish: re-solve the incumbent's assignment with Clarabel, kept if no dearer (ours).
    method: "cuts" (sampled-time cuts, module ``cuts``; ours, the default) or "sos" (the thesis).
    samples: method "cuts": sample times per piece and region to start from; None = degree + 1.
    """
    degree: int = 3
    pieces: int = 6
    basis: str = "legendre"
    duration: float | tuple = 0.5
    coefficient_bound: float | None = None
    multiplier_bound: float | None = None
    radius: float = 0.0
    cost_weight: float = 0.01
    cost_order: int | None = None
    continuity: int | None = None
    gap: float = 0.01
    time_limit: float | None = None
    backend: str | None = None
    settings: dict | None = None
    disjunction: str = "bigm"
    implied: bool = True
    warm_start_tries: int | None = None
    polish: bool = True
    method: str = "cuts"
    samples: int | None = None

    def __post_init__(self):
        def bad(name, want):
            raise UAVError(f"PlannerOptions.{name} must be {want}, got {getattr(self, name)!r}")

        def integer(name, lo, optional=False):
            v = getattr(self, name)
            if optional and v is None:
                return
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                bad(name, f"an integer >= {lo}" + (" or None" if optional else ""))

        def number(name, lo, strict, optional=False):
            v = getattr(self, name)
            if optional and v is None:
                return
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) \
                    or not np.isfinite(v) or v < lo or (strict and v == lo):
                bad(name, f"a finite number {'>' if strict else '>='} {lo:g}"
                    + (" or None" if optional else ""))

        integer("degree", 1)
        integer("pieces", 1)
        integer("warm_start_tries", 0, optional=True)
        integer("samples", 2, optional=True)
        integer("cost_order", 1, optional=True)
        integer("continuity", 0, optional=True)
        number("coefficient_bound", 0.0, True, optional=True)
        number("multiplier_bound", 0.0, True, optional=True)
        number("radius", 0.0, False)
        number("cost_weight", 0.0, True)
        number("time_limit", 0.0, True, optional=True)
        if self.time_limit is not None and self.time_limit > 1e9:
            bad("time_limit", "seconds in (0, 1e9] or None")
        if isinstance(self.gap, bool) or not (np.isfinite(self.gap) and 0 <= self.gap < 1):
            bad("gap", "a relative gap in [0, 1)")
        d = np.asarray(self.duration, dtype=float) if not isinstance(self.duration, str) else None
        if d is None or d.size < 1 or not np.all(np.isfinite(d)) or np.any(d <= 0):
            bad("duration", "positive seconds per piece (one, or one per piece)")
        if self.method not in ("cuts", "sos"):
            bad("method", "'cuts' or 'sos'")
        if self.disjunction not in ("bigm", "hull"):
            bad("disjunction", "'bigm' or 'hull'")
        if self.basis not in ("legendre", "monomial"):
            bad("basis", "'legendre' or 'monomial'")

    def for_world(self, box) -> "PlannerOptions":
        """These options with the bounds left None set for a world in ``box`` = (lower, upper)
        (None: a world of unknown extent gets the original 100)."""
        B = world_bound(box)
        return replace(self, coefficient_bound=self.coefficient_bound or B,
                       multiplier_bound=self.multiplier_bound or B)

    def space(self, dim: int) -> TrajectorySpace:
        d = self.duration
        key = float(d) if np.isscalar(d) else tuple(np.asarray(d, dtype=float).ravel().tolist())
        return trajectory_space(self.basis, self.degree, self.pieces, dim, key)

    @property
    def solver(self) -> str:
        """The back-end used: ``backend``, or by method and degree when it is None (above)."""
        return self.solver_for(self.method)

    def solver_for(self, method: str, formulation: str = "regions") -> str:
        """The back-end for a model of ``method``'s kind ("sos": with cones above degree 1) and
        ``formulation`` ("regions", or "faces": always SCIP, see ``backend``)."""
        if self.backend is not None:
            return self.backend
        if formulation == "faces":
            return "scip"
        return "bnb" if self.degree == 1 or method == "cuts" else "scip"

    @property
    def tries(self) -> int:
        """``warm_start_tries``, or when it is None: 1 for "cuts", 3 with bnb, 20 with SCIP."""
        if self.warm_start_tries is not None:
            return self.warm_start_tries
        if self.method == "cuts":
            return 1
        return 3 if self.solver == "bnb" else 20

    @property
    def solver_settings(self) -> dict:
        return {} if self.settings is None else dict(self.settings)

    @property
    def order(self) -> int:
        return default_cost_order(self.degree) if self.cost_order is None else self.cost_order

    @property
    def smoothness(self) -> int:
        return default_continuity(self.degree) if self.continuity is None else self.continuity


DEFAULT_BOUND = 100.0   # Drake's MISOSTrajectoryProblem coefficient and multiplier bound


def world_bound(box) -> float:
    """The coefficient and SOS multiplier bound for a world in ``box`` = (lower, upper): the
    original 100, or the largest |coordinate| or width of the box if that is larger."""
    if box is None:
        return DEFAULT_BOUND
    lower, upper = (np.asarray(v, dtype=float) for v in box)
    extent = max(float(np.abs(lower).max()), float(np.abs(upper).max()),
                 float((upper - lower).max()))
    return max(DEFAULT_BOUND, extent) if np.isfinite(extent) else DEFAULT_BOUND


def asked_settings(options: PlannerOptions, backend: str, method: str) -> dict:
    """What a plan was asked for, as a result's ``settings``: the back-end that ran, the method,
    degree, pieces, gap and time limit."""
    return {"backend": backend, "method": method, "degree": options.degree,
            "pieces": options.pieces, "gap": options.gap, "time_limit": options.time_limit}


def bounds_note(options: PlannerOptions) -> str:
    """The bounds a 'no trajectory' claim rests on, for its message."""
    return (f" with coefficients within +-{options.coefficient_bound:g} and SOS multipliers "
            f"within +-{options.multiplier_bound:g} (PlannerOptions.coefficient_bound, "
            f"multiplier_bound)")


@lru_cache(maxsize=64)
def trajectory_space(basis: str, degree: int, pieces: int, dim: int, duration) -> TrajectorySpace:
    """One TrajectorySpace per shape (its maps depend on nothing else; they are read-only, and
    its equality rows are cached on it)."""
    return TrajectorySpace(Basis(basis, degree), pieces, dim, duration)


def shrink(regions, radius: float) -> list[Polytope]:
    """Regions with the robot radius subtracted from b (rows are unit: an inward offset); the
    given (immutable) polytopes themselves when the radius is 0."""
    out = []
    for i, P in enumerate(regions):
        if not isinstance(P, Polytope):
            raise UAVError(f"region {i} must be a geometry.Polytope, got {type(P).__name__}")
        out.append(P if radius == 0 else Polytope(P.A, P.b - radius))
    return out


def region_chain(regions: list[Polytope], bc: BoundaryConditions, n_pieces: int,
                 adj: np.ndarray | None = None) -> list[int]:
    """Shortest chain of overlapping regions from one holding the start to one holding the goal.

    ``time`` of the result is the whole call: warm start, model build, solve and polish.
    Raises StartOutsideRegionsError / DisconnectedRegionsError with what is wrong: consecutive
    pieces meet at a point, so each step of the chain must be an overlap, and N pieces reach at
    most N regions.
    """
    if not regions:
        raise StartOutsideRegionsError("no safe regions were given")
    dims = {P.dim for P in regions}
    if dims != {bc.dim}:
        raise UAVError(f"regions are {sorted(dims)}-D, start and goal {bc.dim}-D")
    starts = [r for r, P in enumerate(regions) if P.contains(bc.start)]
    goals = {r for r, P in enumerate(regions) if P.contains(bc.goal)}
    if not starts:
        raise StartOutsideRegionsError(f"start {bc.start.tolist()} lies in none of the "
                                       f"{len(regions)} regions (after the robot radius)")
    if not goals:
        raise StartOutsideRegionsError(f"goal {bc.goal.tolist()} lies in none of the "
                                       f"{len(regions)} regions (after the robot radius)")
    adj = overlap_graph(regions) if adj is None else adj
    prev = {r: -1 for r in starts}
    queue = deque(starts)
    while queue:
        r = queue.popleft()
        if r in goals:
            chain = [r]
            while prev[chain[-1]] >= 0:
                chain.append(prev[chain[-1]])
            chain = chain[::-1]
            if len(chain) > n_pieces:
                raise DisconnectedRegionsError(
                    f"the shortest chain of overlapping regions from start to goal, "
                    f"{chain}, needs {len(chain)} pieces; only {n_pieces} are planned")
            return chain
        for s in np.flatnonzero(adj[r]):
            if int(s) not in prev:
                prev[int(s)] = r
                queue.append(int(s))
    raise DisconnectedRegionsError(f"no chain of overlapping regions joins the start (in "
                                   f"regions {starts}) to the goal (in {sorted(goals)})")


def reachable(regions: list[Polytope], bc: BoundaryConditions, n_pieces: int,
              adj: np.ndarray | None = None) -> np.ndarray:
    """(R, N) bool: region r can hold piece j, i.e. it is within j overlap steps of a region
    holding the start and within N-1-j of one holding the goal."""
    adj = (overlap_graph(regions) if adj is None else adj).astype(int)
    R = len(regions)

    def hops(mask):
        dist = np.where(mask, 0, n_pieces + 1)
        frontier = mask.copy()
        for k in range(1, n_pieces):
            frontier = (adj @ frontier > 0) & (dist > k)
            dist[frontier] = k
        return dist
    from_start = hops(np.array([P.contains(bc.start) for P in regions]))
    to_goal = hops(np.array([P.contains(bc.goal) for P in regions]))
    j = np.arange(n_pieces)
    return (from_start[:, None] <= j[None]) & (to_goal[:, None] <= (n_pieces - 1 - j)[None]) \
        if R else np.zeros((0, n_pieces), dtype=bool)


def coefficient_bounds(space: TrajectorySpace, regions: list[Polytope], bound: float, box=None):
    """Bounds on the basis coefficients implied by every piece staying in the bounding box
    [c - h, c + h] of the regions (``box``: it as (lower, upper), if the caller has it),
    intersected with +-bound. Shifted Legendre: C_0 is the mean of the piece,
    |C_k| = (2k+1) |int (P - c) Phi_k| <= (2k+1) h int |Phi_k| (k >= 1). The monomial basis,
    and regions unbounded along an axis, get +-bound only."""
    d1, n = space.basis.size, space.n
    lo, hi = np.full((space.N, d1, n), -bound), np.full((space.N, d1, n), bound)
    if space.basis.kind != "legendre":
        return lo.reshape(-1), hi.reshape(-1)
    try:
        lower, upper = bounding_box(regions) if box is None else box
    except UnboundedPolytopeError:
        return lo.reshape(-1), hi.reshape(-1)
    c, h = (upper + lower) / 2, (upper - lower) / 2
    k = np.arange(d1)
    half = np.outer((2 * k + 1) * space.basis.abs_integrals, h)
    centre = np.zeros((d1, n))
    centre[0] = c
    lo = np.maximum(lo, centre - half)
    hi = np.minimum(hi, centre + half)
    return lo.reshape(-1), hi.reshape(-1)


def splits(chain: list[int], n_pieces: int, limit: int) -> list[np.ndarray]:
    """Up to ``limit`` ways to assign N pieces to a chain of L <= N regions in order (each region
    at least one piece), the most even first (by largest minus smallest share, then in
    lexicographic order of the shares). Built spread by spread, so the C(N-1, L-1) ways are
    never all listed (1.6e8 for 1000 pieces over 4 regions)."""
    L = len(chain)
    want = min(limit, math.comb(n_pieces - 1, L - 1)) if L else 0
    out: list[tuple[int, ...]] = []
    for spread in range(n_pieces):
        if len(out) >= want:
            break
        # depth-first in lexicographic order: (shares so far, their sum, min, max)
        stack = [((), 0, n_pieces, 1)]
        while stack and len(out) < want:
            parts, total, mn, mx = stack.pop()
            k = L - len(parts)
            if k == 0:
                if mx - mn == spread:
                    out.append(parts)
                continue
            lo, hi = (max(1, mx - spread), mn + spread) if parts else (1, n_pieces)
            rest = n_pieces - total
            first, last = max(lo, rest - (k - 1) * hi), min(hi, rest - (k - 1) * lo)
            stack.extend((parts + (p,), total + p, min(mn, p), max(mx, p))
                         for p in range(last, first - 1, -1))
    return [np.repeat(chain, sizes) for sizes in out]


def initial_assignment(space, bc, regions, chain, options, deadline: float | None = None):
    """Cheapest feasible split of the shortest region chain (convex solves): a warm start, as
    (assignment, ConvexSolution), or None. No further split is tried after ``deadline``
    (a perf_counter time)."""
    best = None
    for a in splits(chain, options.pieces, options.tries):
        if deadline is not None and time.perf_counter() > deadline:
            break
        sol = polish(space, bc, regions, a, options)
        if sol.status == "optimal" and (best is None or sol.objective < best[1].objective):
            best = (a, sol)
    return best


def build(regions: list[Polytope], bc: BoundaryConditions, options: PlannerOptions,
          adj: np.ndarray | None = None, box=None):
    """The model of eqs. 3.20-3.24; returns (model, coefficients C, assignment H, space).

    ``options.disjunction == "bigm"``: H[r, j] => SOS identity of piece j in region r, as big-M
    rows (thesis 3.2.2). ``"hull"``: piece j is split into copies C = sum_r C_r with
    |C_r| <= bound H[r, j] and the homogenised identity b H[r, j] - A P_{j,r}(t) = SOS for every
    r: the convex-hull (perspective) form of the same disjunction, no big-M (our addition).
    """
    m, C, H, space = assignment_model(regions, bc, options, adj, box)
    R, N, d = len(regions), options.pieces, options.degree
    B = options.coefficient_bound
    if options.disjunction == "bigm":
        rows, consts, z = [], [], []
        for r, P in enumerate(regions):
            M, c = space.face_rows(np.arange(N), P.A, P.b)
            rows.append(M)
            consts.append(c)
            z.append(np.repeat(H.idx[r], P.n_faces))       # polynomials ordered (piece, face)
        Q = sp.vstack(rows, format="csr") @ C + np.concatenate(consts)
        add_nonnegative(m, Q, d, Var(np.concatenate(z)), options.multiplier_bound, "in_region")
    elif options.disjunction == "hull":
        Cr = m.add_vars((R, space.nvar), lb=-B, ub=B, name="C_region")
        m.add(C - Cr.sum(axis=0) == 0.0, "split")
        spread_H = sp.kron(sp.identity(N), np.ones((space.block, 1)))   # H[r, j] per entry
        for r, P in enumerate(regions):
            m.add(Cr[r] - B * (spread_H @ H[r]) <= 0.0, "copy_bound")
            m.add(Cr[r] + B * (spread_H @ H[r]) >= 0.0, "copy_bound")
            M, c = space.face_rows(np.arange(N), P.A, P.b)
            Hb = sp.csr_array((c, (np.arange(c.size), np.repeat(np.arange(N), c.size // N))),
                              shape=(c.size, N))                   # b_l H[r, j] at power 0
            add_nonnegative(m, M @ Cr[r] + Hb @ H[r], d, None, options.multiplier_bound,
                            f"in_region{r}")
    else:
        raise UAVError(f"disjunction must be 'bigm' or 'hull', not {options.disjunction!r}")
    return m, C, H, space


def assignment_model(regions: list[Polytope], bc: BoundaryConditions, options: PlannerOptions,
                     adj: np.ndarray | None = None, box=None):
    """What every formulation shares (eqs. 3.20, 3.21, 3.23, 3.24): coefficients C, binaries H
    with one region per piece, boundary and continuity rows, the cost, and (``options.implied``)
    the implied bounds and rows; containment (eq. 3.22) is added by the caller. ``adj``,
    ``box``: the regions' overlap_graph and bounding_box, if the caller has them."""
    space = options.space(bc.dim)
    R, N = len(regions), options.pieces
    m = Model("uav-regions", problem_class="uav")
    B = options.coefficient_bound
    lo, hi = coefficient_bounds(space, regions, B, box) if options.implied else (-B, B)
    C = m.add_vars(space.nvar, lb=lo, ub=hi, name="C")
    adj = overlap_graph(regions) if adj is None and options.implied else adj
    allowed = reachable(regions, bc, N, adj) if options.implied else np.ones((R, N))
    H = m.add_vars((R, N), ub=allowed.astype(float), kind="binary", name="H")
    if options.implied:
        r, s = np.nonzero(~adj)
        if r.size and N > 1:     # consecutive pieces share a point, so their regions overlap
            m.add(Var(H.idx[r][:, :-1].reshape(-1)) + Var(H.idx[s][:, 1:].reshape(-1)) <= 1.0,
                  "overlap")
    E, rhs = space.equality_rows(bc, options.smoothness)
    m.add(E @ C == rhs, "boundary")
    m.exactly_one(H, axis=0, name="one_region")
    F, w = space.cost_squares(options.order, options.cost_weight)
    m.add_cost_squares(F @ C, w)
    return m, C, H, space


def plan(regions, boundary: BoundaryConditions, options: PlannerOptions = PlannerOptions()) -> UAVResult:
    """Solve eqs. 3.20-3.24 for the given safe regions (Polytopes, e.g. from IRIS).

    ``time`` of the result is the whole call: warm start, model build, solve and polish.
    Raises StartOutsideRegionsError / DisconnectedRegionsError before solving when no plan can
    exist, InfeasiblePlanError when the solver proves there is none.
    """
    t0 = time.perf_counter()
    used = shrink(regions, options.radius)
    adj, box = overlaps_and_box(used)        # one LP for both
    if box is None:
        try:
            box = bounding_box(used)
        except GeometryError:            # unbounded or empty: said where it matters, below
            box = None
    options = options.for_world(box)
    chain = region_chain(used, boundary, options.pieces, adj)
    if options.method == "cuts":
        return plan_by_cuts(used, boundary, chain, adj, box, options, t0)
    if options.method != "sos":
        raise UAVError(f"method must be 'cuts' or 'sos', not {options.method!r}")
    m, C, H, space = build(used, boundary, options, adj, box)
    ws = None
    deadline = None if options.time_limit is None else t0 + options.time_limit
    start = (initial_assignment(space, boundary, used, chain, options, deadline)
             if options.tries else None)
    if start is not None:
        H0 = np.zeros((len(used), options.pieces))
        H0[start[0], np.arange(options.pieces)] = 1.0
        ws = {H: H0}
    res = solve(m, options.solver, time_limit=options.time_limit, gap=options.gap,
                warm_start=ws, settings=options.solver_settings)
    if res.status == "infeasible":
        raise InfeasiblePlanError(f"no trajectory of {options.pieces} degree-{options.degree} "
                                  f"pieces through these {len(used)} regions{bounds_note(options)}:"
                                  f" {res.message}")
    asked = {**asked_settings(options, res.backend, "sos"),
             "backend_settings": {k: v for k, v in res.settings.items() if k != "params"}}
    stats = {"warm_start": res.warm_start, "check": None, "solve_time": res.time}
    common = dict(regions=used, boundary=boundary, continuity=options.smoothness,
                  status=res.status, nodes=res.nodes, message=res.message, settings=asked,
                  stats=stats)
    if not res.has_solution:
        return UAVResult(trajectory=None, assignment=np.full(options.pieces, -1),
                         bound=res.bound, time=time.perf_counter() - t0, **common)
    stats["check"] = res.check(1e-5).ok
    stats["incumbent_objective"] = res.objective
    assignment = np.argmax(np.round(res.value(H)), axis=0)
    traj, objective = space.trajectory(res.value(C)), res.objective
    if options.polish:
        sol = polish(space, boundary, used, assignment, options)
        if sol.status == "optimal" and sol.objective <= objective * (1 + 1e-6) + 1e-9:
            traj, objective = sol.trajectory, sol.objective
            stats["polished"] = True
    return UAVResult(trajectory=traj, assignment=assignment, objective=objective,
                     bound=min(res.bound, objective), time=time.perf_counter() - t0, **common)


def plan_by_cuts(used, boundary, chain, adj, box, options, t0) -> UAVResult:
    """``plan`` with ``method="cuts"``: see ``cuts``; every plan returned is an assignment's
    SOS program solved by Clarabel, or the master's own plan, checked exactly."""
    m, C, H, space = assignment_model(used, boundary, options, adj, box)
    allowed = m.ub[H.idx] > 0.5
    items = [Containment((int(r), int(j)), int(j), used[r].A, used[r].b, int(H.idx[r, j]))
             for r, j in np.argwhere(allowed)]
    where = {it.key: k for k, it in enumerate(items)}
    hint = None
    if options.tries:      # the most even split of the shortest chain, as binaries
        first = splits(chain, options.pieces, 1)[0]
        hint = np.array(sorted(where[(int(r), j)] for j, r in enumerate(first)))
    deadline = None if options.time_limit is None else t0 + options.time_limit
    act, sol, bound, status, nodes, log = solve_by_cuts(
        m, C, H, space, boundary, items, options, options.solver, hint, deadline,
        f"through these {len(used)} regions{bounds_note(options)}")
    asked = {**asked_settings(options, options.solver, "cuts"), "warm_start": hint is not None}
    if sol is None and hint is not None:    # stopped before a plan: the hint's, if it has one
        fallback = cut_polish(space, boundary, [items[k] for k in hint], options)
        if fallback.status == "optimal":
            act, sol = hint, fallback
    common = dict(regions=used, boundary=boundary, continuity=options.smoothness, status=status,
                  nodes=nodes, message=loop_message(log, status, "left a region"),
                  settings=asked, stats={"rounds": log})
    if sol is None:
        return UAVResult(trajectory=None, assignment=np.full(options.pieces, -1), bound=bound,
                         time=time.perf_counter() - t0, **common)
    assignment = np.full(options.pieces, -1)
    for k in act:
        r, j = items[k].key
        assignment[j] = r
    return UAVResult(trajectory=sol.trajectory, assignment=assignment, objective=sol.objective,
                     bound=min(bound, sol.objective), time=time.perf_counter() - t0, **common)


def polish(space, boundary, regions, assignment, options):
    """The convex program of one assignment (Clarabel); see convex.solve_fixed."""
    cons = [(j, regions[r].A, regions[r].b) for j, r in enumerate(assignment)]
    return solve_fixed_with(options, space, boundary, cons)


