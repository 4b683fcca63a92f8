"""The footstep MIQCQP of thesis 2.2.4 written in :mod:`contactmip.mip`.

Plan indices j = 0, 1 are the current feet (fixed; index 0 is ``problem.first``, right by
default); j = 2..N+1 are the free steps, feet alternating (even j like index 0). Per free step k = j - 2: region binaries ``H[:, k]``
(eq. 2.1), sin/cos sector binaries (eqs. 2.7-2.8), a trim binary ``t[k]`` (eq. 2.10) with
``sum_r H[r, k] + t[k] = 1`` (Drake ``footstepMISOCP_grb``: a trimmed step sits on a known
pose and needs no region), two reachability cones (eqs. 2.5-2.6), yaw/height limits and
displacement bounds. The trim reward is written as a cost ``w_trim (1 - t)`` per used step, so
the objective is non-negative and its relative gap meaningful; the optimum is the same.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from contactmip.mip import Constraint, Model, Var, vstack
from contactmip.mip.expr import Affine

from .errors import FootstepProblemError
from .problem import FootstepProblem
from .trig import Sectors, SharedSectors, cos_sectors, sin_sectors, yaw_range

# a big enough box for the "loose" (original, +-100 m) bounds
LOOSE_BOX = 100.0


@dataclass(frozen=True)
class FormulationOptions:
    """Formulation levers (each measured by ``python -m bench.footsteps --levers``).

    sectors: "separate" (Drake: a sin and a cos sector per step, linked by adjacency rows) or
        "shared" (one binary per segment of their common refinement; equivalent).
    tight_bounds: per-step yaw and position bounds from the step limits, region and sector
        pruning, tight trim big-M (True) or the original's +-100 m box and full yaw range.
    symmetry: trimmed steps get their initial foot's sector, so no binary of an unused step
        is free (trim to initial only).
    """

    sectors: str = "separate"
    tight_bounds: bool = True
    symmetry: bool = True

    def __post_init__(self):
        if self.sectors not in ("separate", "shared"):
            raise FootstepProblemError("options.sectors must be 'separate' or 'shared'")


@dataclass
class FootstepModel:
    """The built model and the handles of its variables."""

    model: Model
    problem: FootstepProblem
    options: FormulationOptions
    f: Var  # (N+2, 4) poses x, y, z, yaw
    cs: Var  # (N+2, 2) approximate cos, sin of yaw
    H: Var  # (R, N) region binaries
    t: Var  # (N,) trim binaries
    sector_vars: dict[str, Var]  # {"sin": S, "cos": C} or {"shared": Z}, each (L, N)
    trig: "SectorTables"
    yaw_bounds: np.ndarray  # (N+2, 2)
    trimmable: np.ndarray  # bool (N,): steps that may be trimmed
    extras: dict = field(default_factory=dict)
    cost_offset: float = 0.0  # the goal cost's constant left out of the model (see _goal_cost)

    @property
    def n_steps(self) -> int:
        return self.problem.n_steps

    def sector_of(self, yaw: float, name: str, k: int) -> int:
        """Index of the segment of sector variable ``name`` used for ``yaw`` at step k: the one
        whose tangent point is nearest (the exact one on a boundary tie), among admissible."""
        s_tab = self.trig.segments[name]
        ub = self.model.ub[self.sector_vars[name].idx[:, k]]
        cand = [l for l in s_tab.containing(yaw, 1e-7) if ub[l] > 0.5]
        if not cand:
            raise FootstepProblemError(f"yaw {yaw:.4f} of step {k + 2} is outside its sectors")
        mid = 0.5 * (s_tab.lo + s_tab.hi)
        return int(min(cand, key=lambda l: abs(yaw - mid[l])))


@dataclass(frozen=True)
class SectorTables:
    """Segments per sector variable and the tangent lines each one selects.

    ``segments[name]``: the yaw segments of sector variable ``name``; ``lines[name]``: pairs
    (column of ``cs``: 0 cos, 1 sin; table of lines) that variable switches.
    """

    segments: dict
    lines: dict

    @classmethod
    def build(cls, kind: str, yaw0: float) -> "SectorTables":
        if kind == "separate":
            s, c = sin_sectors(yaw0), cos_sectors(yaw0)
            return cls({"sin": s, "cos": c}, {"sin": [(1, s)], "cos": [(0, c)]})
        sh = SharedSectors.build(yaw0)
        return cls({"shared": sh.sin}, {"shared": [(1, sh.sin), (0, sh.cos)]})

    def line_table(self, col: int) -> Sectors:
        return next(tab for lines in self.lines.values() for c, tab in lines if c == col)

    def cos_sin_values(self, yaw: float) -> list[tuple[float, float]]:
        """Every (c, s) the sectors admit at ``yaw``."""
        if "shared" in self.segments:
            c_tab, s_tab = self.line_table(0), self.line_table(1)
            idx = s_tab.containing(yaw)
            return [(float(c_tab.slope[l] * yaw + c_tab.icept[l]),
                     float(s_tab.slope[l] * yaw + s_tab.icept[l])) for l in idx]
        return [(float(c), float(s)) for c in self.line_table(0).values(yaw)
                for s in self.line_table(1).values(yaw)]


def step_bounds(problem: FootstepProblem, tight: bool) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (N+2, 4) of every pose: the step limits chained from the start
    (each move changes x, y by at most the circles' reach box, yaw within the per-step limits,
    z within dz), intersected with the regions' union box; or the original's +-100 m box."""
    N, robot = problem.n_steps, problem.robot
    P = N + 2
    s0 = np.stack([problem.start(problem.foot_of(0)), problem.start(problem.foot_of(1))])
    y_lo, y_hi = yaw_range(s0[0, 3])
    lb = np.empty((P, 4))
    ub = np.empty((P, 4))
    lb[:2], ub[:2] = s0, s0
    if not tight:
        lb[2:, :3] = s0[0, :3] - LOOSE_BOX
        ub[2:, :3] = s0[0, :3] + LOOSE_BOX
        lb[2:, 3], ub[2:, 3] = y_lo, y_hi
        return lb, ub
    boxes = np.stack([r.bounds for r in problem.regions])  # (R, 4, 2): x, y, yaw, z
    union_lo = np.array([boxes[:, 0, 0].min(), boxes[:, 1, 0].min(), boxes[:, 3, 0].min()])
    union_hi = np.array([boxes[:, 0, 1].max(), boxes[:, 1, 1].max(), boxes[:, 3, 1].max()])
    reach = robot.reach_box()
    for j in range(2, P):
        foot = problem.foot_of(j)
        ylo, yhi = robot.yaw_limits(foot)
        prev_lo, prev_hi = lb[j - 1].copy(), ub[j - 1].copy()
        step = np.array([reach, reach, 0.0])
        lo = np.concatenate([prev_lo[:2] - step[:2], [prev_lo[2] - robot.dz[0]], [prev_lo[3] + ylo]])
        hi = np.concatenate([prev_hi[:2] + step[:2], [prev_hi[2] + robot.dz[1]], [prev_hi[3] + yhi]])
        if robot.trim_to == "initial":  # a trimmed step sits on its foot's start pose
            lo = np.minimum(lo, problem.start(foot))
            hi = np.maximum(hi, problem.start(foot))
        lo[:3] = np.maximum(lo[:3], np.minimum(union_lo, problem.start(foot)[:3]))
        hi[:3] = np.minimum(hi[:3], np.maximum(union_hi, problem.start(foot)[:3]))
        lo[3], hi[3] = max(lo[3], y_lo), min(hi[3], y_hi)
        lb[j], ub[j] = lo, hi
    return lb, ub


def build_model(problem: FootstepProblem, options: FormulationOptions | None = None) -> FootstepModel:
    """The MIQCQP of thesis 2.2.4 for ``problem`` as a :class:`contactmip.mip.Model`."""
    opts = options or FormulationOptions()
    robot, W = problem.robot, problem.weights
    N, R = problem.n_steps, len(problem.regions)
    P = N + 2
    m = Model(problem.name, problem_class="footstep")
    lb, ub = step_bounds(problem, opts.tight_bounds)
    f = m.add_vars((P, 4), lb=lb, ub=ub, name="f")
    yaw0 = problem.start(problem.foot_of(0))[3]
    trig = SectorTables.build(opts.sectors, yaw0)
    # c, s bounds: exact for the two current feet, the sector lines' range over the yaw bounds
    cs_lb, cs_ub = np.full((P, 2), -1.0), np.full((P, 2), 1.0)
    for j in range(2):
        cs_lb[j] = cs_ub[j] = [np.cos(lb[j, 3]), np.sin(lb[j, 3])]
    c_tab, s_tab = trig.line_table(0), trig.line_table(1)
    if opts.tight_bounds:
        for j in range(2, P):
            cs_lb[j, 0], cs_ub[j, 0] = c_tab.range_over(lb[j, 3], ub[j, 3])
            cs_lb[j, 1], cs_ub[j, 1] = s_tab.range_over(lb[j, 3], ub[j, 3])
    cs = m.add_vars((P, 2), lb=cs_lb, ub=cs_ub, name="cs")

    # region binaries, pruned when the region's box is out of the step's reach
    boxes = np.stack([r.bounds for r in problem.regions])
    H_ub = np.ones((R, N))
    if opts.tight_bounds:
        for k in range(N):
            j = k + 2
            out = ((boxes[:, 0, 0] > ub[j, 0]) | (boxes[:, 0, 1] < lb[j, 0]) |
                   (boxes[:, 1, 0] > ub[j, 1]) | (boxes[:, 1, 1] < lb[j, 1]) |
                   (boxes[:, 2, 0] > ub[j, 3]) | (boxes[:, 2, 1] < lb[j, 3]))
            H_ub[out, k] = 0.0
    H = m.add_vars((R, N), ub=H_ub, kind="binary", name="H")
    trimmable = np.ones(N, dtype=bool)
    if robot.trim_to == "final":
        trimmable[-2:] = False  # the last two steps are the final poses
    t = m.add_vars(N, ub=trimmable.astype(float), kind="binary", name="t")
    m.add(H.sum(axis=0) + t == 1.0, "region_or_trim")  # eq. 2.2 (+ trim, footstepMISOCP_grb)

    free = f[2:]
    _region_rows(m, problem, free, H, H_ub)

    # eqs. 2.7-2.8: sector binaries => yaw in the segment and c, s on its tangent line
    sector_vars = {}
    for name, table in trig.segments.items():
        adm = np.stack([table.admissible(lb[k + 2, 3], ub[k + 2, 3]) for k in range(N)], axis=1) \
            if opts.tight_bounds else np.ones((table.size, N), dtype=bool)
        Z = m.add_vars((table.size, N), ub=adm.astype(float), kind="binary", name=name)
        m.exactly_one(Z, axis=0, name=f"{name}_one")
        sector_vars[name] = Z
        parts = []
        for l in range(table.size):
            ks = np.flatnonzero(adm[l])
            if not ks.size:
                continue
            yaw = free[ks, 3]
            z = Z.idx[l, ks]
            parts += [(z, yaw >= table.lo[l]), (z, yaw <= table.hi[l])]
            parts += [(z, cs[2:][ks, col] - tab.slope[l] * yaw == tab.icept[l])
                      for col, tab in trig.lines[name]]
        _implies_all(m, parts, f"sector_{name}")
    if opts.sectors == "separate":  # sin and cos sectors of one step are adjacent (aligned centres)
        S, C = sector_vars["sin"], sector_vars["cos"]
        L = S.shape[0]
        band = sp.diags_array([np.ones(L - 1), np.ones(L), np.ones(L - 1)], offsets=[-1, 0, 1])
        K = sp.kron(band, sp.identity(N), format="csr")
        m.add(K @ S.flatten() - C.flatten() >= 0.0, "sin_near_cos")
        m.add(K @ C.flatten() - S.flatten() >= 0.0, "cos_near_sin")
    _consecutive_sectors(m, problem, sector_vars, trig, t)

    # trimming (eq. 2.10)
    d0 = np.zeros((N, 4))  # pose difference of a trimmed pair (both on their start poses)
    for k in range(N):
        j = k + 2
        d0[k] = problem.start(problem.foot_of(j)) - problem.start(problem.foot_of(j - 1))
    relax = np.zeros(N)
    if robot.trim_to == "initial":
        target = np.stack([problem.start(problem.foot_of(k + 2)) for k in range(N)])
        m.implies(Var(np.repeat(t.idx, 4), "t"), free.flatten() == target.reshape(-1), name="trim")
        m.add(t[1:] - t[:-1] <= 0.0, "trim_first")  # trimmed steps come first
        relax[:] = 1.0
        if opts.symmetry:
            for name, Z in sector_vars.items():
                for k in range(N):
                    l0 = _start_sector(trig.segments[name], problem.start(problem.foot_of(k + 2))[3],
                                       m.ub[Z.idx[:, k]])
                    m.add(Z[l0, k] - t[k] >= 0.0, f"{name}_trimmed")
    else:
        ks = np.flatnonzero(trimmable)
        last = np.where((ks % 2) == (N - 1) % 2, N + 1, N)  # same foot as step k + 2
        m.implies(Var(np.repeat(t.idx[ks], 4), "t"),
                  free[ks].flatten() - f[last].flatten() == 0.0, name="trim")
        if ks.size > 1:
            m.add(t[ks[:-1]] - t[ks[1:]] <= 0.0, "trim_last")  # trimmed steps come last

    # yaw, height and xy displacement limits between consecutive steps, relaxed on trimmed pairs
    D = free - f[1:-1]  # (N*4) row-major: step k, component
    lo_lim, hi_lim = np.empty((N, 4)), np.empty((N, 4))
    reach = robot.reach_box()
    for k in range(N):
        ylo, yhi = robot.yaw_limits(problem.foot_of(k + 2))
        lo_lim[k] = [-reach, -reach, -robot.dz[0], ylo]
        hi_lim[k] = [reach, reach, robot.dz[1], yhi]
    lo_t = (np.minimum(lo_lim, d0) - lo_lim) * relax[:, None]
    hi_t = (np.maximum(hi_lim, d0) - hi_lim) * relax[:, None]
    T4 = Var(np.repeat(t.idx, 4), "t")
    m.add(D - lo_t.reshape(-1) * T4 >= lo_lim.reshape(-1), "step_lo")
    m.add(D - hi_t.reshape(-1) * T4 <= hi_lim.reshape(-1), "step_hi")

    # eqs. 2.5-2.6: reachability cones from the stance step j - 1, relaxed by a tight M when
    # both steps are trimmed (then they are the fixed start feet)
    c_prev, s_prev = cs[1:-1, 0], cs[1:-1, 1]
    dx, dy = f[2:, 0] - f[1:-1, 0], f[2:, 1] - f[1:-1, 1]
    mirror = np.array([1.0 if problem.foot_of(k + 1) == "right" else -1.0 for k in range(N)])
    for i, (p, d) in enumerate(zip(robot.circles, robot.radii)):
        py = p[1] * mirror  # centre of circle i in each stance's frame (y mirrored for left)
        ex = dx - p[0] * c_prev + py * s_prev
        ey = dy - p[0] * s_prev - py * c_prev
        for k in range(N):
            M = _trim_cone_M(problem, k + 2, np.array([p[0], py[k]]), d, trig) if relax[k] else 0.0
            m.add_soc(d + M * t[k] if M > 0 else d, vstack([ex[k], ey[k]]), name=f"reach{k + 2}.{i}")

    # cost: relative displacements, goal on the last two steps, w_trim per used step
    w_rel = np.tile(np.asarray(W.relative, float), (N, 1))
    w_rel[-1] = W.relative_final
    if robot.relative_cost == "nominal":  # deviation from the nominal step R~ [0, +-w]
        ny = robot.nominal_width * mirror
        rel = [dx + ny * s_prev, dy - ny * c_prev, f[2:, 2] - f[1:-1, 2], f[2:, 3] - f[1:-1, 3]]
        order = np.arange(4 * N).reshape(4, N).T.reshape(-1)  # to row-major (step, component)
        D_cost = vstack(rel)[order]
    else:
        D_cost = D
    _cost_squares(m, D_cost, w_rel.reshape(-1))
    offset = _goal_cost(m, problem, f, lb, ub)
    w_trim = W.trim_reward(robot)
    if w_trim > 0:
        m.add_cost_linear(w_trim * (1.0 - t[np.flatnonzero(trimmable)]))
    if problem.goal_tolerance is not None:
        for j in (N, N + 1):
            m.add_soc(problem.goal_tolerance, f[j, :2] - problem.goal_foot(problem.foot_of(j))[:2],
                      name=f"goal{j}")
    yb = np.stack([lb[:, 3], ub[:, 3]], axis=1)
    return FootstepModel(m, problem, opts, f, cs, H, t, sector_vars, trig, yb, trimmable,
                         cost_offset=offset)


def _goal_cost(m: Model, problem: FootstepProblem, f: Var, lb: np.ndarray, ub: np.ndarray) -> float:
    """The goal cost sum_i w_i (f_i - g_i)^2 on the last two poses, written as the model's part
    and a constant left out of the model (returned).

    With p the goal clipped to the poses' bounds, w (f - g)^2 = w (f - p)^2 + 2 w (p - g)(f - p)
    + w (p - g)^2, the first two terms >= 0 on the bounds. The constant (about w |g|^2 for a
    goal far beyond reach) is left out, so the solver's relative gap measures the part a plan
    can change; a goal within reach gives p = g: the plain squares and no constant.
    """
    N = problem.n_steps
    g = np.stack([problem.goal_foot(problem.foot_of(j)) for j in (N, N + 1)]).reshape(-1)
    w = np.tile(np.asarray(problem.weights.goal, float), 2)
    p = np.clip(g, lb[N:].reshape(-1), ub[N:].reshape(-1))
    expr = f[N:].flatten() - p
    _cost_squares(m, expr, w)
    lin = 2.0 * w * (p - g)
    far = np.flatnonzero(lin != 0.0)
    if far.size:
        m.add_cost_linear(expr[far] * lin[far])
    return float(np.sum(w * (p - g) ** 2))


def _region_rows(m: Model, problem: FootstepProblem, free: Var, H: Var, H_ub: np.ndarray) -> None:
    """Eq. 2.1: ``H[r, k] => A_r [x y yaw]_j <= b_r  and  n_r . [x y z]_j = n_r . p_r`` for every
    admissible (region, step), written as coefficient triplets in one pass (the same rows, in the
    same order, as one sparse product per region would give; docs/tuning.md)."""
    cols_xyyaw = free.idx[:, [0, 1, 3]]
    cols_xyz = free.idx[:, :3]
    rows, cols, vals, lo, hi, z = [], [], [], [], [], []
    r0 = 0
    for r, region in enumerate(problem.regions):
        ks = np.flatnonzero(H_ub[r] > 0)
        if not ks.size:
            continue
        mr, nk = region.b.size, ks.size
        # A_r rows of every step in ks: row (i, q) has A_r[q] on step ks[i]'s (x, y, yaw)
        rows.append(r0 + np.repeat(np.arange(nk * mr), 3))
        cols.append(np.repeat(cols_xyyaw[ks], mr, axis=0).reshape(-1))
        vals.append(np.tile(region.A.reshape(-1), nk))
        lo.append(np.full(nk * mr, -np.inf))
        hi.append(np.tile(region.b, nk))
        z.append(np.repeat(H.idx[r, ks], mr))
        r0 += nk * mr
        # the plane row of every step in ks
        rows.append(r0 + np.repeat(np.arange(nk), 3))
        cols.append(cols_xyz[ks].reshape(-1))
        vals.append(np.tile(region.normal, nk))
        lo.append(np.full(nk, float(region.normal @ region.point)))
        hi.append(lo[-1])
        z.append(H.idx[r, ks])
        r0 += nk
    if not r0:
        return
    expr = Affine._of(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), r0,
                      np.zeros(r0))
    m.implies(Var(np.concatenate(z), "region"),
              Constraint(expr, np.concatenate(lo), np.concatenate(hi)), name="region")


def _implies_all(m: Model, parts, name: str) -> None:
    """One ``implies`` for many (binary columns, constraint) pairs: z_i = 1 => row i."""
    z = np.concatenate([np.broadcast_to(zi, (c.size,)) for zi, c in parts])
    con = Constraint(vstack([c.expr for _, c in parts]), np.concatenate([c.lo for _, c in parts]),
                     np.concatenate([c.hi for _, c in parts]))
    m.implies(Var(z, name), con, name=name)


def _cost_squares(m: Model, expr, w: np.ndarray) -> None:
    keep = np.flatnonzero(w > 0)
    if keep.size:
        m.add_cost_squares(expr[keep], w[keep])


def _start_sector(table: Sectors, yaw: float, ub: np.ndarray) -> int:
    cand = [l for l in table.containing(yaw, 1e-9) if ub[l] > 0.5]
    mid = 0.5 * (table.lo + table.hi)
    return int(min(cand, key=lambda l: abs(yaw - mid[l])))


def _consecutive_sectors(m, problem, sector_vars, trig, t) -> None:
    """A step moves at most one sector from the previous one, in the direction its yaw limits
    allow (footstepMISOCP); only written when the yaw step is narrower than every segment.
    Rows ``sum_{d in moves} Z[l + d, k] + t[k] - Z[l, k - 1] >= 0`` (relaxed on trimmed steps)."""
    robot, N = problem.robot, problem.n_steps
    for name, Z in sector_vars.items():
        L = Z.shape[0]
        rows, cols, vals, t_rows = [], [], [], []
        r = 0
        for k in range(1, N):
            ylo, yhi = robot.yaw_limits(problem.foot_of(k + 2))
            if max(abs(ylo), abs(yhi)) > trig.segments[name].min_width:
                continue
            moves = [d for d in (-1, 0, 1) if (d < 0 and ylo < 0) or d == 0 or (d > 0 and yhi > 0)]
            for l in range(L):
                nxt = [l + d for d in moves if 0 <= l + d < L]
                rows += [r] * (len(nxt) + 1)
                cols += [n * N + k for n in nxt] + [l * N + k - 1]
                vals += [1.0] * len(nxt) + [-1.0]
                t_rows.append(k)
                r += 1
        if not r:
            continue
        A = sp.csr_array((vals, (rows, cols)), shape=(r, L * N))
        T = sp.csr_array((np.ones(r), (np.arange(r), t_rows)), shape=(r, N))
        m.add(A @ Z.flatten() + T @ t >= 0.0, f"{name}_step")


def _trim_cone_M(problem: FootstepProblem, j: int, p: np.ndarray, d: float, trig) -> float:
    """Smallest M with ||D0 - R~ p|| <= d + M for a trimmed pair (j - 1, j) on the start feet,
    over every (c, s) the sectors admit at the stance's start yaw (exact for j - 1 = 1)."""
    a, b = problem.start(problem.foot_of(j - 1)), problem.start(problem.foot_of(j))
    D0 = b[:2] - a[:2]
    if j - 1 <= 1:
        pairs = [(np.cos(a[3]), np.sin(a[3]))]
    else:
        pairs = trig.cos_sin_values(a[3])
    worst = max(np.linalg.norm(D0 - np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]])) for c, s in pairs)
    return float(max(0.0, worst - d) * (1 + 1e-9) + 1e-9)
