"""A fast heuristic plan to warm-start the MIQCQP: relax, fix the trims, relax again, round the
regions and sectors, and complete the continuous part by one convex solve (Clarabel).

Each number of trimmed steps near the relaxation's is tried; the cheapest feasible rounding is
returned as a complete variable vector of the compiled model.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactmip.mip import StandardForm
from contactmip.mip.convex import solve_relaxation

from .formulation import FootstepModel


@dataclass
class HeuristicStart:
    x: np.ndarray
    objective: float
    n_trimmed: int
    tried: int


def _fix(var, values) -> dict[int, float]:
    return dict(zip(var.idx.reshape(-1).tolist(), np.asarray(values, float).reshape(-1).tolist()))


def trim_pattern(fm: FootstepModel, n_trim: int) -> np.ndarray:
    """Trim binaries with ``n_trim`` unused steps (at the start, or before the final pair)."""
    t = np.zeros(fm.n_steps)
    ks = np.flatnonzero(fm.trimmable)
    if n_trim:
        t[ks[:n_trim] if fm.problem.robot.trim_to == "initial" else ks[-n_trim:]] = 1.0
    return t


def round_binaries(fm: FootstepModel, x: np.ndarray, t: np.ndarray) -> dict[int, float]:
    """Integer values from a relaxed point: trims ``t``, each used step's most-weighted
    admissible region, each step's sector from its yaw."""
    fix = _fix(fm.t, t)
    H = x[fm.H.idx]
    H_ub = fm.model.ub[fm.H.idx]
    yaw = x[fm.f.idx[2:, 3]]
    Hv = np.zeros_like(H)
    for k in range(fm.n_steps):
        if t[k] < 0.5:
            Hv[np.argmax(np.where(H_ub[:, k] > 0.5, H[:, k], -np.inf)), k] = 1.0
    fix.update(_fix(fm.H, Hv))
    for name, Z in fm.sector_vars.items():
        Zv = np.zeros(Z.shape)
        for k in range(fm.n_steps):
            Zv[fm.sector_of(float(yaw[k]), name, k), k] = 1.0
        fix.update(_fix(Z, Zv))
    return fix


def rounding_start(fm: FootstepModel, std: StandardForm, max_candidates: int = 4) -> HeuristicStart | None:
    """The cheapest feasible rounding over up to ``max_candidates`` trim counts, or None."""
    rel = solve_relaxation(std)
    if rel.status != "optimal":
        return None
    n_trimmable = int(fm.trimmable.sum())
    centre = float(rel.x[fm.t.idx].sum())
    counts = sorted(range(n_trimmable + 1), key=lambda n: abs(n - centre))[:max_candidates]
    best, tried = None, 0
    for n in counts:
        t = trim_pattern(fm, n)
        rel_t = solve_relaxation(std, fix=_fix(fm.t, t))
        if rel_t.status != "optimal":
            continue
        tried += 1
        sol = solve_relaxation(std, fix=round_binaries(fm, rel_t.x, t))
        if sol.status != "optimal":
            continue
        x = sol.x
        x[std.integer] = np.round(x[std.integer])
        res = std.residuals(x)
        if max(res.values()) > 1e-6:
            continue
        obj = std.objective(x)
        if best is None or obj < best.objective:
            best = HeuristicStart(x, obj, n, tried)
    if best is not None:
        best.tried = tried
    return best


def standing_still(fm: FootstepModel, std: StandardForm) -> HeuristicStart | None:
    """Every trimmable step trimmed (with trim to initial: the robot stays where it stands),
    completed by one convex solve and checked against every row; None if that is infeasible.
    A witness that the model is feasible when a solver says otherwise."""
    t = trim_pattern(fm, int(fm.trimmable.sum()))
    rel_t = solve_relaxation(std, fix=_fix(fm.t, t))
    if rel_t.status != "optimal":
        return None
    sol = solve_relaxation(std, fix=round_binaries(fm, rel_t.x, t))
    if sol.status != "optimal":
        return None
    x = sol.x
    x[std.integer] = np.round(x[std.integer])
    if max(std.residuals(x).values()) > 1e-6:
        return None
    return HeuristicStart(x, std.objective(x), int(t.sum()), 1)


def steps_start(fm: FootstepModel, moves) -> dict | None:
    """Binaries placing ``moves`` (Steps with regions, e.g. the unexecuted rest of the previous
    receding-horizon plan) last, after trimmed steps; None when they do not fit the model."""
    if fm.problem.robot.trim_to != "initial" or not moves:
        return None
    moves = list(moves)[: fm.n_steps]
    pad = fm.n_steps - len(moves)
    if fm.problem.foot_of(2 + pad) != moves[0].foot:
        moves, pad = moves[:-1], pad + 1
    if not moves or any(s.region is None for s in moves):
        return None
    t = np.r_[np.ones(pad), np.zeros(len(moves))]
    H = np.zeros(fm.H.shape)
    H_ub = fm.model.ub[fm.H.idx]
    out = {fm.t: t}
    for i, s in enumerate(moves):
        if H_ub[s.region, pad + i] < 0.5:
            return None
        H[s.region, pad + i] = 1.0
    out[fm.H] = H
    for name, Z in fm.sector_vars.items():
        Zv = np.zeros(Z.shape)
        for k in range(fm.n_steps):
            yaw = fm.problem.start(fm.problem.foot_of(k + 2))[3] if k < pad else moves[k - pad].pose[3]
            try:
                Zv[fm.sector_of(float(yaw), name, k), k] = 1.0
            except ValueError:
                return None
        out[Z] = Zv
    return out
