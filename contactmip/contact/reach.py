"""State-dependent bounds of the horizon MIQP and the pairs that cannot switch (thesis 5.3.2).

Thesis 5.3.2 takes big-M from interval arithmetic over the variable bounds and notes that a
tighter M comes from maximising each gap over the other constraints, an LP when the binaries are
left out. :func:`reach` does that step by step along the horizon, from ``x0``, on the *window*
of one step ``k``: the columns ``(x_k, u_k, w_k, x_{k+1})``, the dynamics rows (eq. 5.1),
every gap ``y_k = Yx x_{k+1} + Yw w_k + y0 >= 0`` (eq. 5.3, each side of a complementarity pair
is non-negative), the position gaps at ``x_k`` too (for ``k >= 1``), and the box of each column. Step ``k``'s box
of ``x_k`` is what step ``k - 1`` proved, so every bound holds at every point of the MIQP
(induction over ``k``; ``x_0`` is fixed). Per step, with one LP per quantity (HiGHS):

- **closed pairs**: ``min y_i > 0`` -- the gap cannot close at step ``k``, so by eq. 5.5d the
  force is 0 and the binary 0 (``z = 1`` would need ``y_i = 0``);
- **force bounds**: ``w_i <= max { w_i : window, y_i = 0 }``, because a positive force needs a
  zero gap (eq. 5.3: ``w_i y_i = 0``); the impulse a force can give is bounded by the velocity
  change it may cause (eq. 5.1a over the velocity box) with its own contact closed. An
  infeasible LP means ``y_i = 0`` is unreachable: force 0, binary 0, as above;
- **active pairs**: ``{ window, w_i = 0 }`` infeasible -- the force must be positive, so the gap
  is 0 and the binary 1;
- **state bounds**: ``min / max`` of each entry of ``x_{k+1}`` under the tightened forces
  (eq. 5.1a bounds the velocity change by the impulses, eq. 5.1b the position by the velocity);
- **gap bounds**: ``min / max`` of each ``y_i`` (the interval big-M would use, but over the
  window instead of the box of ``x_{k+1}``).

Each LP optimum is widened by ``margin (1 + |value|)`` before it becomes a bound (the LP is
solved to HiGHS' tolerances, not exactly), and a gap counts as unable to close only above
``margin`` as well.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from contactmip.mip.bigm import interval_range

from .errors import InvalidStateError
from .lcs import LCS

FREE, OFF, ON = -1, 0, 1  # binary status: free, fixed to 0 (no force), fixed to 1 (gap zero)


@dataclass
class Reach:
    """Bounds proven along the horizon; ``z_fixed`` is FREE, OFF or ON per pair and step."""

    x_lb: np.ndarray  # (N+1, nx)
    x_ub: np.ndarray
    w_ub: np.ndarray  # (N, nf); forces are >= 0
    gap_lb: np.ndarray  # (N, nf)
    gap_ub: np.ndarray
    z_fixed: np.ndarray  # (N, nf) int8
    lps: int
    time: float

    @property
    def fixed(self) -> int:
        """How many binaries are fixed."""
        return int((self.z_fixed != FREE).sum())


class _Window:
    """The LP of one step (module doc) in one HiGHS instance; steps differ only in bounds."""

    def __init__(self, lcs: LCS, nu: int):
        import highspy

        from contactmip.mip.adapters import highs_lp, new_highs

        nx, nf = lcs.nx, lcs.nf
        self.nx, self.nu, self.nf = nx, nu, nf
        self.cu, self.cw, self.cn = nx, nx + nu, nx + nu + nf  # column offsets of u, w, x+
        self.n = nx + nu + nf + nx
        pos = np.flatnonzero(~lcs.Yw.any(axis=1) & ~lcs.Yx[:, nx // 2:].any(axis=1))
        Z = np.zeros
        A = np.block([
            [lcs.Fx, lcs.Fu, lcs.Fw, lcs.Ex],                              # dynamics (5.1)
            [Z((nf, nx)), Z((nf, nu)), lcs.Yw, lcs.Yx],                    # gaps at k+1 (5.3)
            [lcs.Yx[pos], Z((pos.size, nu)), Z((pos.size, nf)), Z((pos.size, nx))],  # at k
        ])
        self.inf = highspy.kHighsInf
        self.row_lo = np.concatenate([lcs.e0, -lcs.y0, -lcs.y0[pos]])
        self.row_hi = np.concatenate([lcs.e0, np.full(nf + pos.size, self.inf)])
        self.gap_row = nx  # first gap row
        self.y0 = lcs.y0
        lp = highs_lp(A, self.row_lo, self.row_hi, np.zeros(self.n), np.zeros(self.n))
        self.h = new_highs()
        self.h.passModel(lp)
        self.Yrow = sp.csr_array(np.hstack([Z((nf, nx + nu)), lcs.Yw, lcs.Yx]))
        self.status = highspy.HighsModelStatus
        self.lps = 0

    def set_box(self, lb: np.ndarray, ub: np.ndarray) -> None:
        self.lb, self.ub = lb.copy(), ub.copy()
        idx = np.arange(self.n, dtype=np.int32)
        self.h.changeColsBounds(self.n, idx, self.lb, self.ub)

    def set_col(self, j: int, lo: float, hi: float) -> None:
        self.lb[j], self.ub[j] = lo, hi
        self.h.changeColBounds(int(j), float(lo), float(hi))

    def gaps_at_start(self, on: bool) -> None:
        """The position gaps at ``x_k`` as rows (``k >= 1``: step ``k - 1``'s gap rows) or not
        (``k = 0``: the MIQP does not constrain ``x_0``'s gaps, which may be slightly negative)."""
        rows = np.arange(self.gap_row + self.nf, self.row_lo.size, dtype=np.int32)
        lo = self.row_lo[rows] if on else np.full(rows.size, -self.inf)
        self.h.changeRowsBounds(rows.size, rows, lo, self.row_hi[rows])

    def set_gap(self, i: int, fixed_zero: bool) -> None:
        """Gap row ``i`` as ``y_i = 0`` or back to ``y_i >= 0``."""
        r = self.gap_row + i
        self.h.changeRowBounds(int(r), float(self.row_lo[r]),
                               float(self.row_lo[r]) if fixed_zero else self.inf)

    def optimum(self, cost: dict[int, float] | sp.csr_array, sense: float):
        """``min sense * c.x`` over the window: ``(value of c.x, "optimal")`` or
        ``(None, "infeasible" | "unknown")``."""
        c = np.zeros(self.n)
        if isinstance(cost, dict):
            for j, v in cost.items():
                c[j] = v
        else:
            c[cost.indices] = cost.data
        self.h.changeColsCost(self.n, np.arange(self.n, dtype=np.int32), sense * c)
        self.h.run()
        self.lps += 1
        st = self.h.getModelStatus()
        if st == self.status.kInfeasible:
            return None, "infeasible"
        if st != self.status.kOptimal:
            return None, "unknown"
        return sense * self.h.getInfo().objective_function_value, "optimal"

    def gap(self, i: int, sense: float):
        """``min`` (sense 1) or ``max`` (sense -1) of the gap ``y_i`` over the window."""
        v, st = self.optimum(self.Yrow[[i]], sense)
        return (None if v is None else v + self.y0[i]), st


def reach(lcs: LCS, x0, N: int, x_lb, x_ub, u_lb, u_ub, w_ub, margin: float = 1e-6,
          passes: int = 1, rounds: int = 4) -> Reach:
    """Bounds of every horizon variable from ``x0`` (module doc), given the valid boxes the
    horizon starts from (``x_lb, x_ub`` of shape (N+1, nx), ``u_lb, u_ub`` (N, nu), ``w_ub``
    (N, nf)). ``passes`` repeats the force / state LPs of a step on the tightened window;
    ``rounds`` bounds the exclusion rounds of :func:`_max_force`."""
    t0 = time.perf_counter()
    x_lb, x_ub = np.array(x_lb, float), np.array(x_ub, float)
    w_ub = np.array(w_ub, float)
    nx, nf, nu = lcs.nx, lcs.nf, np.shape(u_lb)[1]
    x_lb[0] = x_ub[0] = np.asarray(x0, float)
    win = _Window(lcs, nu)
    z = np.full((N, nf), FREE, dtype=np.int8)
    g_lb, g_ub = np.zeros((N, nf)), np.zeros((N, nf))

    def widen(v, up):
        return v + margin * (1 + abs(v)) if up else v - margin * (1 + abs(v))

    for k in range(N):
        win.set_box(np.concatenate([x_lb[k], u_lb[k], np.zeros(nf), x_lb[k + 1]]),
                    np.concatenate([x_ub[k], u_ub[k], w_ub[k], x_ub[k + 1]]))
        win.gaps_at_start(k > 0)
        if win.optimum({}, 1.0)[1] == "infeasible":
            raise InvalidStateError(f"horizon step {k}: its rows admit no point within the bounds "
                                    f"(the state {x0} cannot be continued)")
        for _ in range(passes):
            for i in range(nf):
                if z[k, i] != FREE:
                    continue
                lo, st = win.gap(i, 1.0)
                if st == "optimal" and lo > margin:
                    z[k, i], w_ub[k, i] = OFF, 0.0
                    win.set_col(win.cw + i, 0.0, 0.0)
                    continue
                hi, st = _max_force(win, i, z[k] == FREE, w_ub[k], rounds)
                if st == "infeasible":
                    z[k, i], w_ub[k, i] = OFF, 0.0
                    win.set_col(win.cw + i, 0.0, 0.0)
                elif st == "optimal":
                    w_ub[k, i] = min(w_ub[k, i], max(0.0, widen(hi, True)))
                    win.set_col(win.cw + i, 0.0, w_ub[k, i])
            for i in range(nf):
                if z[k, i] != FREE:
                    continue
                win.set_col(win.cw + i, 0.0, 0.0)
                _, st = win.optimum({}, 1.0)
                win.set_col(win.cw + i, 0.0, w_ub[k, i])
                if st == "infeasible":
                    z[k, i] = ON
            for j in range(nx):
                col = win.cn + j
                for sense in (1.0, -1.0):
                    v, st = win.optimum({col: 1.0}, sense)
                    if st != "optimal":
                        continue
                    if sense > 0:
                        x_lb[k + 1, j] = max(x_lb[k + 1, j], widen(v, False))
                    else:
                        x_ub[k + 1, j] = min(x_ub[k + 1, j], widen(v, True))
                x_lb[k + 1, j] = min(x_lb[k + 1, j], x_ub[k + 1, j])
                win.set_col(col, x_lb[k + 1, j], x_ub[k + 1, j])
        g_lb[k], g_ub[k] = interval_range(win.Yrow, win.y0, win.lb, win.ub)
        g_lb[k] = np.maximum(g_lb[k], 0.0)
        for i in range(nf):
            if z[k, i] == ON:
                g_ub[k, i] = 0.0
                continue
            for sense in (1.0, -1.0):
                v, st = win.gap(i, sense)
                if st != "optimal":
                    continue
                if sense > 0:
                    g_lb[k, i] = max(g_lb[k, i], widen(v, False))
                else:
                    g_ub[k, i] = min(g_ub[k, i], max(0.0, widen(v, True)))
            if z[k, i] == FREE and g_lb[k, i] > margin:
                z[k, i], w_ub[k, i] = OFF, 0.0
    return Reach(x_lb, x_ub, w_ub, g_lb, np.maximum(g_ub, g_lb), z, win.lps,
                 time.perf_counter() - t0)


def _max_force(win: _Window, i: int, free: np.ndarray, w_ub: np.ndarray, rounds: int):
    """``max w_i`` over the window with ``y_i = 0`` (a positive force needs a zero gap, eq. 5.3),
    where every other force ``w_l`` the optimum uses whose gap cannot be zero together with
    ``y_i`` (the window with ``y_i = y_l = 0`` is infeasible) is set to 0, since at any point
    with ``w_i > 0`` that gap is positive and its force zero (eq. 5.5d); re-solved up to
    ``rounds`` times. Returns ``(value, status)`` as :meth:`_Window.optimum`."""
    win.set_gap(i, True)
    checked, zeroed = {i}, []
    for _ in range(rounds):
        hi, st = win.optimum({win.cw + i: 1.0}, -1.0)
        if st != "optimal":
            break
        w = np.asarray(win.h.getSolution().col_value)[win.cw: win.cw + win.nf]
        used = [l for l in np.argsort(-w) if w[l] > 1e-6 and free[l] and l not in checked]
        new = False
        for l in used:
            checked.add(l)
            win.set_gap(l, True)
            _, st_l = win.optimum({}, 1.0)
            win.set_gap(l, False)
            if st_l == "infeasible":
                win.set_col(win.cw + l, 0.0, 0.0)
                zeroed.append(l)
                new = True
        if not new:
            break
    else:
        hi, st = win.optimum({win.cw + i: 1.0}, -1.0)
    for l in zeroed:
        win.set_col(win.cw + l, 0.0, w_ub[l])
    win.set_gap(i, False)
    return hi, st
