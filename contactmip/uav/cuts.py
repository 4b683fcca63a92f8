"""Mixed-integer trajectory problems solved by sampled-time cuts (our addition to thesis 3.2.3).

A containment "piece j satisfies A P_j(t) <= b for all t in [0, 1]" (eq. 3.5 for a region,
eq. 3.25 for an obstacle face, the domain box) is relaxed to "at the times T": linear rows
a_l' P_j(t) <= b_l for t in T, implied by its binary (H[r, j] of a region, H_o[f, j] of a face;
none for the domain). That master problem is an MIQP over the coefficients and binaries alone,
no Gram matrices, solved by our branch and bound; its proven bound is a lower bound on the
exact problem and on the SOS MISOCP of eqs. 3.20-3.25 (both are restrictions of it). The
master's incumbent is then checked exactly (``polynomial_maxima``: the maximum of every active
face polynomial over [0, 1]). If it is inside, it is a plan and an upper bound. If not, the time of
each violated face's maximum is added to T, and the incumbent's active containments are solved
as the convex SOS program (``polish``), which gives a certified plan and an upper bound. The
loop stops when the bounds meet within the gap. For degree 1, T = {0, 1} is exact (eq. 3.12),
so one master solve is the whole plan.
"""
from __future__ import annotations

from dataclasses import dataclass
import time

import numpy as np
import scipy.sparse as sp

from ..mip import Var, solve
from .convex import ConvexSolution, solve_fixed_with
from .errors import InfeasiblePlanError
from .trajectory import polynomial_maxima

# a face is cut when its polynomial exceeds b by more than this (faces are unit rows: metres);
# the exact check of the result (UAVResult.verify) uses 1e-6
CUT_TOLERANCE = 1e-7


@dataclass(frozen=True)
class Containment:
    """A P_j(t) <= b for all t in [0, 1], for piece ``piece``, implied by binary column ``z``
    (None: always). ``key`` is the caller's name for it, e.g. (region, piece). Containments of
    one polytope should share one ``A`` array: their sample rows are then built as one block."""

    key: tuple
    piece: int
    A: np.ndarray
    b: np.ndarray
    z: int | None = None


def add_samples(m, space, C, items, times) -> None:
    """The rows of ``items`` (Containments) at ``times``: implications of their binaries, plain
    rows where z is None; each kind as one sparse matrix (``TrajectorySpace.sample_entries``
    of every polytope's items at once)."""
    groups: dict[int, list] = {}
    for it in items:
        groups.setdefault(id(it.A), []).append(it)
    T = len(times)
    parts = {True: ([], [], [], []), False: ([], [], [], [])}   # values, columns, rhs, binaries
    for group in groups.values():
        h = group[0].A.shape[0]
        vals, cols = space.sample_entries([it.piece for it in group], group[0].A, times)
        rhs = np.concatenate([np.tile(it.b, T) for it in group])      # rows (piece, time, face)
        z = np.repeat([-1 if it.z is None else it.z for it in group], T * h)
        for implied, keep in ((True, z >= 0), (False, z < 0)):
            if keep.any():
                for store, part in zip(parts[implied], (vals[keep], cols[keep], rhs[keep],
                                                        z[keep])):
                    store.append(part)
    for implied, (vals, cols, rhs, z) in parts.items():
        if not vals:
            continue
        rows = space.rows_matrix(np.concatenate(vals), np.concatenate(cols)) @ C
        if implied:
            m.implies(Var(np.concatenate(z)), rows <= np.concatenate(rhs), name="sample")
        else:
            m.add(rows <= np.concatenate(rhs), "sample")


def violated_times(traj, items) -> dict[int, float]:
    """Index in ``items`` -> the time of its worst face's maximum, for each containment that the
    trajectory breaks somewhere in [0, 1] (found exactly, ``polynomial_maxima``: one call for
    the faces of every item)."""
    if not items:
        return {}
    p = traj.power
    f = np.concatenate([p[it.piece] @ it.A.T for it in items], axis=1)   # a_l' P_j(t)
    f[0] -= np.concatenate([it.b for it in items])
    worst, where = polynomial_maxima(f)
    out, start = {}, 0
    for k, it in enumerate(items):
        w, t = worst[start:start + it.b.size], where[start:start + it.b.size]
        start += it.b.size
        if w.size and w.max() > CUT_TOLERANCE:
            out[k] = float(t[int(w.argmax())])
    return out


def polish(space, bc, items, options) -> ConvexSolution:
    """The convex SOS program of a set of containments (Clarabel; convex.solve_fixed)."""
    return solve_fixed_with(options, space, bc, [(it.piece, it.A, it.b) for it in items])


def loop_message(log, status: str, broke: str) -> str:
    """The result's message for a cut loop's ``log``; ``broke`` says what a stalled master's
    plan did (e.g. "left a region")."""
    message = f"{len(log)} rounds of cuts, {sum(e['cuts'] for e in log)} sample times added"
    if status == "stalled":
        message += (f"; stalled: the master's plan {broke} only at times already sampled (its "
                    f"solver's tolerance), so the gap could not be closed by cuts")
    return message


def solve_by_cuts(m, C, Z, space, bc, items, options, backend, hint, deadline, what):
    """The cut loop. ``m`` holds everything but containment; ``Z`` every binary of the model;
    ``items`` the Containments; ``backend`` solves the master; ``hint``: item indices whose
    binaries warm-start the first master (the back-end completes them), or None; ``what``
    names the problem in errors. Returns (best active indices, best ConvexSolution or
    None, lower bound, status, nodes, log); status "stalled" when the master's plan breaks a
    containment only at times already sampled (by its solver's tolerance), so no cut could
    make progress."""
    initial = np.linspace(0.0, 1.0, options.degree + 1 if options.samples is None
                          else max(int(options.samples), 2))
    add_samples(m, space, C, items, initial)
    sampled = [list(initial) for _ in items]
    z = np.array([-1 if it.z is None else it.z for it in items])

    def binaries(act):
        on = z[act]
        return np.isin(Z.idx, on[on >= 0]).astype(float)
    best_act, best = None, None
    solved = set()                                   # active sets polished
    lower, nodes, log = -np.inf, 0, []
    t_start = time.perf_counter()
    while True:
        remaining = None if deadline is None else deadline - time.perf_counter()
        if remaining is not None and remaining <= 0:
            return best_act, best, lower, "time_limit", nodes, log
        ws = None if hint is None else {Z: binaries(hint)}
        if best is not None:
            ws = {C: best.trajectory.coefficients.reshape(-1), Z: binaries(best_act)}
        res = solve(m, backend, gap=options.gap, time_limit=remaining, warm_start=ws,
                    settings=options.solver_settings)
        nodes += res.nodes
        if res.status == "infeasible":
            if best is None:
                raise InfeasiblePlanError(
                    f"no trajectory of {options.pieces} degree-{options.degree} pieces {what}: "
                    f"even the sampled relaxation (after {len(log)} rounds of cuts) is "
                    f"infeasible: {res.message}")
            lower = max(lower, best.objective)   # the relaxation holds every feasible plan
            return best_act, best, lower, "optimal", nodes, log
        lower = max(lower, res.bound)
        if not res.has_solution:
            return best_act, best, lower, res.status, nodes, log
        act = np.flatnonzero((z < 0) | (res.x[np.maximum(z, 0)] > 0.5))
        traj = space.trajectory(res.value(C))
        cuts = {int(act[k]): t for k, t in violated_times(traj, [items[k] for k in act]).items()}
        if not cuts:   # the master's plan is exact (checked above): no polish needed
            if best is None or res.objective < best.objective:
                best_act, best = act, ConvexSolution("optimal", traj, res.objective, 0.0,
                                                     "the master's plan")
        elif tuple(act) not in solved:
            solved.add(tuple(act))
            sol = polish(space, bc, [items[k] for k in act], options)
            if sol.status == "optimal" and (best is None or sol.objective < best.objective):
                best_act, best = act, sol
        upper = np.inf if best is None else best.objective
        log.append({"time": time.perf_counter() - t_start, "bound": lower, "objective": upper,
                    "master": res.objective, "master_bound": res.bound, "cuts": len(cuts),
                    "nodes": res.nodes})
        if upper - lower <= options.gap * max(abs(upper), 1e-10):
            return best_act, best, lower, "optimal", nodes, log
        if not cuts:   # within the master's gap, or the master stopped early
            return best_act, best, lower, res.status, nodes, log
        new = {k: t for k, t in cuts.items() if min(abs(np.subtract(sampled[k], t))) > 1e-9}
        if not new:    # violated only at times already sampled: by the master's tolerance
            return best_act, best, lower, "stalled", nodes, log
        for k, t in new.items():
            add_samples(m, space, C, [items[k]], [t])
            sampled[k].append(t)
