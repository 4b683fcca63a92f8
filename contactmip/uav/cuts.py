"""The region-assignment problem solved by sampled-time cuts (our addition to thesis 3.2.3).

"Piece j lies in region r for all t in [0, 1]" (eq. 3.5) is relaxed to "at the times T[r, j]":
linear rows a_l' P_j(t) <= b_l for t in T[r, j], implied by H[r, j]. That master problem is an
MIQP over (C, H) alone, no Gram matrices, solved by our branch and bound; its proven bound is a
lower bound on the exact problem and on the SOS MISOCP of eqs. 3.20-3.24 (both are
restrictions of it). The master's incumbent is then checked exactly (``face_extrema``: the
maximum of every face polynomial over [0, 1]). If it is inside, it is a plan and an upper
bound. If not, the time of each violated face's maximum is added to T, and the incumbent's
assignment is solved as the convex SOS program (``polish``), which gives a certified plan and
an upper bound. The loop stops when the bounds meet within the gap. For degree 1, T = {0, 1}
is exact (eq. 3.12), so one master solve is the whole plan.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..mip import Var, solve
from .convex import ConvexSolution
from .errors import InfeasiblePlanError
from .trajectory import face_extrema

# a face is cut when its polynomial exceeds b by more than this (faces are unit rows: metres);
# the exact check of the result (UAVResult.verify) uses 1e-6
CUT_TOLERANCE = 1e-7


def add_samples(m, space, C, H, regions, pairs, times) -> None:
    """H[r, j] => a_l' P_j(t) <= b_l for (r, j) in ``pairs`` and t in ``times`` (one block of
    implications; rows from ``TrajectorySpace.sample_rows``, a matrix per region)."""
    mats, rhs, z = [], [], []
    for r in sorted({r for r, _ in pairs}):
        js = [j for s, j in pairs if s == r]
        R = space.sample_rows(js, regions[r].A, times)
        mats.append(R)
        rhs.append(np.tile(regions[r].b, len(times) * len(js)))
        z.append(np.repeat(H.idx[r, js], len(times) * regions[r].n_faces))
    if mats:
        R = sp.vstack(mats, format="csr")
        m.implies(Var(np.concatenate(z)), R @ C <= np.concatenate(rhs), name="sample")


def violated_times(traj, assignment, regions) -> dict[tuple[int, int], float]:
    """(region, piece) -> the time of the worst face's maximum, for each piece that leaves its
    region somewhere in [0, 1] (found exactly, ``face_extrema``)."""
    out = {}
    p = traj.power
    for j, r in enumerate(assignment):
        P = regions[int(r)]
        worst, where = face_extrema(p[j], P.A, P.b)
        if worst.max() > CUT_TOLERANCE:
            out[(int(r), j)] = float(where[int(worst.argmax())])
    return out


def solve_by_cuts(m, C, H, space, regions, allowed, options, polish, warm, deadline):
    """The cut loop. ``m`` holds everything but containment; ``polish(assignment)`` solves one
    assignment's SOS program; ``warm`` is (assignment, ConvexSolution) or None. Returns
    (best assignment, best ConvexSolution or None, lower bound, status, nodes, log); status
    "stalled" when the master's plan leaves a region only at times already sampled (by its
    solver's tolerance), so no cut could make progress."""
    pairs = [tuple(map(int, p)) for p in np.argwhere(allowed)]
    initial = np.linspace(0.0, 1.0, options.degree + 1 if options.samples is None
                          else max(int(options.samples), 2))
    add_samples(m, space, C, H, regions, pairs, initial)
    sampled = {p: list(initial) for p in pairs}
    best_a, best = warm if warm is not None else (None, None)
    solved = set() if best_a is None else {tuple(best_a)}     # assignments polished
    lower, nodes, log = -np.inf, 0, []
    t_start = time.perf_counter()
    while True:
        remaining = None if deadline is None else deadline - time.perf_counter()
        if remaining is not None and remaining <= 0:
            return best_a, best, lower, "time_limit", nodes, log
        ws = None
        if best is not None:
            Hw = np.zeros(H.shape)
            Hw[best_a, np.arange(space.N)] = 1.0
            ws = {C: best.trajectory.coefficients.reshape(-1), H: Hw}
        res = solve(m, options.solver, gap=options.gap, time_limit=remaining, warm_start=ws,
                    settings=options.solver_settings)
        nodes += res.nodes
        if res.status == "infeasible":
            if best is None:
                raise InfeasiblePlanError(
                    f"no trajectory of {options.pieces} degree-{options.degree} pieces through "
                    f"these {len(regions)} regions: even the sampled relaxation (after "
                    f"{len(log)} rounds of cuts) is infeasible: {res.message}")
            lower = max(lower, best.objective)   # the relaxation holds every feasible plan
            return best_a, best, lower, "optimal", nodes, log
        lower = max(lower, res.bound)
        if not res.has_solution:
            return best_a, best, lower, res.status, nodes, log
        a = np.argmax(np.round(res.value(H)), axis=0)
        traj = space.trajectory(res.value(C))
        cuts = violated_times(traj, a, regions)
        if not cuts:   # the master's plan is exact (checked above): no polish needed
            if best is None or res.objective < best.objective:
                best_a, best = a, ConvexSolution("optimal", traj, res.objective, 0.0,
                                                 "the master's plan")
        elif tuple(a) not in solved:
            solved.add(tuple(a))
            sol = polish(a)
            if sol.status == "optimal" and (best is None or sol.objective < best.objective):
                best_a, best = a, sol
        upper = np.inf if best is None else best.objective
        log.append({"time": time.perf_counter() - t_start, "bound": lower, "objective": upper,
                    "master": res.objective, "master_bound": res.bound, "cuts": len(cuts),
                    "nodes": res.nodes})
        if upper - lower <= options.gap * max(abs(upper), 1e-10):
            return best_a, best, lower, "optimal", nodes, log
        if not cuts:   # within the master's gap, or the master stopped early
            return best_a, best, lower, res.status, nodes, log
        new = {p: t for p, t in cuts.items() if min(abs(np.subtract(sampled[p], t))) > 1e-9}
        if not new:    # violated only at times already sampled: by the master's tolerance
            return best_a, best, lower, "stalled", nodes, log
        for p, t in new.items():
            add_samples(m, space, C, H, regions, [p], [t])
            sampled[p].append(t)
