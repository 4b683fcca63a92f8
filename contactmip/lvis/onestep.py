"""The one-step controller MIQP (thesis 5.3.4) for any number of inputs, re-solved each tick in
one branch-and-bound :class:`~contactmip.mip.bnb.Session`::

    min  dx1' W dx1 + g' dx1 + du' R du
    s.t. Ex x1 + Fx x0 + Fu u + Fw w = e0            (eq. 5.1, the LCS at the current state)
         0 <= w  _|_  y = Yx x1 + Yw w + y0 >= 0     (eq. 5.3, one binary per pair, eq. 5.5)

with the bounds of ``contactmip.contact.add_horizon`` for one step (x1's reach from x0 and the
velocity limits, the effort limits, ``0 <= w <= w_max``) and the contact-mode rows of
``contact.modes`` (per contact separate / stick / slide, per joint at most one limit: binary
combinations no state or input needs, pruned by the Session's propagation before their node
QP is solved). The model is compiled once per weight
pair (W, R); a tick writes the new linearisation's numbers into the same rows and columns
(dynamics, gaps, big-M from interval arithmetic over the tick's box, and the row
``s = g' dx1`` that carries the linear term, so the compiled cost never changes) and re-solves.
The Session starts each tick from the previous tick carried forward: its input applied at the
new state, one LCS step (an LCP solution is a feasible point of the tick's rows, so the search
always has an incumbent), or (``start="previous"``) from the previous answer's contact modes
completed by the Session; with ``mode_start`` the previous answer's modes are also completed at
the new state by one node QP (the optimal mode rarely changes between ticks) and offered as a
second incumbent.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import time

import numpy as np
import scipy.sparse as sp

from contactmip.contact import ContactModel
from contactmip.contact.modes import canonical, mode_cuts
from contactmip.errors import InputError
from contactmip.outcome import relative_gap
from contactmip.mip import Constraint, Model, StandardForm, solve, vstack
from contactmip.mip.bnb import Session

from .errors import NoContactModeError, OneStepLimitError


# the Session's defaults but propagation at every node (with the mode rows it prunes
# inconsistent contact modes before their QP) and the sparse dual engine, whose Farkas rays
# certify infeasible nodes without HiGHS (docs/tuning.md, "One-step controller: mode rows");
# the last 4 certified rays tried on each node first, each node's QP started from its
# parent's saved engine factor, the proximal weight of the force columns (boxes of 100-200
# weights) scaled down by (width / 10)^2, and a node whose box alone (a joint pinned at its
# limit) bounds it past the cutoff pruned before its QP (and each binary's 1 side probed so at
# the root once the starts gave an incumbent), and node QPs capped at 1000 engine iterations
# (feasible ones take at most ~230), and a node QP whose dual objective reaches the cutoff
# stopped there, its multipliers' dual function the certificate, the root's QP included
# (given the starts' cutoff, it is not re-centred below it) ("One-step controller: tick costs");
# no Clarabel root bound (a few ms a tick; "bnb: Clarabel's bound at the root")
SETTINGS = {"propagate": 3, "qp_engine": "sparse", "ray_cache": 4, "restore_states": True,
            "eps_width": 10.0, "box_bound": True, "probe_box": True, "engine_iterations": 1000,
            "cutoff_stop": 0.0, "root_cutoff": True, "root_clarabel": False}


# the largest absolute row residual of an incumbent (bnb's point_tol; the re-check of the answer
# is check_tol): a mode start's point 6e-6 off its rows had undercut a tick's optimum by 7.9e-6
# of its cost, past the 1e-6 gap (docs/tuning.md, "One-step controller: tick costs")
POINT_TOL = 1e-7


@dataclass
class MIQPStep:
    """One tick's answer of :class:`OneStepMIQP`."""

    u: np.ndarray       # input
    cost: float         # dx1' W dx1 + g' dx1 + du' R du at the answer
    bound: float        # proven lower bound of the tick's optimum
    status: str         # "optimal" (within the gap), else the best incumbent's ("time_limit",
    # or "stalled": an optimal answer whose rounding repair left it just outside the gap)
    mode: np.ndarray    # binary per complementarity pair (1: gap zero, force free)
    w: np.ndarray       # force variables of the step (units of total weight)
    x1: np.ndarray      # next state of the linearised step
    nodes: int          # branch-and-bound nodes of the tick
    times: dict         # seconds per part: linearise, update (rows written), search, check


def repaired(res, point: np.ndarray, cost: float, gap: float):
    """``res`` with its point replaced by the repaired ``point`` of cost ``cost``: the bound is
    the search's; an optimal answer whose repair left ``gap`` (relative, at least 1e-6 absolute)
    is "stalled"."""
    status, message = res.status, res.message
    if status == "optimal" and cost - res.bound > max(1e-6, gap * abs(cost)):
        status = "stalled"
        message = f"{message}; repaired off the rounding, at gap {relative_gap(cost, res.bound):.2e}"
    return replace(res, x=point, objective=cost, backend_objective=cost, status=status,
                   message=message)


def _interval_max(E: np.ndarray, c: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Largest value of each row of ``E x + c`` over the box ``[lb, ub]`` (interval arithmetic)."""
    return c + np.maximum(E * ub, E * lb).sum(axis=1)


class OneStepMIQP:
    """``solve(x, W, g, R)``: the one-step MIQP at ``x`` (module doc), exact to ``gap``.

    ``time_limit`` (s, None: none) per tick: a tick that reaches it returns its best incumbent,
    re-checked against the tick's rows, or raises :class:`OneStepLimitError`. ``start``:
    ``"simulated"`` or ``"previous"`` (module doc); ``mode_start``: the previous answer's
    contact modes, completed by a node QP at the new tick, as a second start (docs/tuning.md,
    "One-step controller: tick costs"); ``settings`` go to the Session.
    """

    method = "miqp"

    def __init__(self, cm: ContactModel, dt: float | None = None, gap: float = 1e-6,
                 time_limit: float | None = None, settings: dict | None = None,
                 check_tol: float = 1e-5, start: str = "simulated", mode_start: bool = True):
        self.cm, self.h = cm, float(cm.dt if dt is None else dt)
        if not (np.isfinite(self.h) and self.h > 0):
            raise InputError(f"one-step MIQP: time step must be positive and finite, got {dt}")
        if start not in ("simulated", "previous"):
            raise InputError(f"one-step MIQP: start must be 'simulated' or 'previous', not {start!r}")
        self.gap, self.time_limit, self.settings, self.check_tol = gap, time_limit, settings, check_tol
        lcs = cm.lcs(cm.x_star, self.h)
        self.nf, self.w_max = lcs.nf, lcs.w_max
        nx, nu, nf = cm.nx, cm.nu, self.nf
        self.cols = {"x1": slice(0, nx), "u": slice(nx, nx + nu),
                     "w": slice(nx + nu, nx + nu + nf),
                     "z": slice(nx + nu + nf, nx + nu + 2 * nf)}
        self.n = nx + nu + 2 * nf + 1  # + s, the linear term's column
        C, self._cut_lo, self._cut_hi = mode_cuts(lcs)
        self._cuts = np.zeros((C.shape[0], self.n))
        self._cuts[:, self.cols["z"]] = C
        self.start = start
        self._u: np.ndarray | None = None
        self._z: np.ndarray | None = None  # the previous answer's binaries
        self.mode_start = bool(mode_start)
        self._key: bytes | None = None
        self._pattern = None  # the rows' nonzeros (row, column, CSR indices, CSR indptr)
        self.session: Session | None = None
        self.template: StandardForm | None = None

    # -- the compiled model ----------------------------------------------------------------
    def rows(self, x0: np.ndarray, g: np.ndarray):
        """The tick's (A, lo, hi, lb, ub) in the compiled layout: columns (x1, u, w, z, s);
        rows dynamics (nx, equalities), gaps y >= 0 (nf), force big-M w <= w_max z (nf), gap
        big-M y <= M (1 - z) (nf), s - g'x1 = -g'x* (1), and the contact-mode rows
        ``lo <= C z <= hi`` of ``contact.modes.mode_cuts`` (the same for every tick)."""
        cm, h, nf = self.cm, self.h, self.nf
        nx, n = cm.nx, self.n
        t0 = time.perf_counter()
        lcs = self._lcs = cm.lcs(x0, h)
        self._lin_time = time.perf_counter() - t0
        c = self.cols
        steps = h * cm.v_max
        q0 = x0[: cm.n]
        lb, ub = np.empty(n), np.empty(n)
        lb[c["x1"]] = np.concatenate([np.maximum(cm.q_lo, q0 - steps), -cm.v_max])
        ub[c["x1"]] = np.concatenate([np.minimum(cm.q_hi, q0 + steps), cm.v_max])
        lb[c["u"]], ub[c["u"]] = cm.u_lo, cm.u_hi
        lb[c["w"]], ub[c["w"]] = 0.0, self.w_max
        lb[c["z"]], ub[c["z"]] = 0.0, 1.0
        xl, xu = lb[c["x1"]], ub[c["x1"]]
        gx = g @ np.where(g > 0, xu, xl) - g @ cm.x_star, g @ np.where(g > 0, xl, xu) - g @ cm.x_star
        lb[-1], ub[-1] = gx[1], gx[0]
        # y = Yx x1 + Yw w + y0 over the box; M = its largest value (>= 0)
        Yxw = np.hstack([lcs.Yx, lcs.Yw])
        M = np.maximum(_interval_max(Yxw, lcs.y0, np.concatenate([xl, lb[c["w"]]]),
                                     np.concatenate([xu, ub[c["w"]]])), 0.0)
        m = nx + 3 * nf + 1 + self._cuts.shape[0]
        A = np.zeros((m, n))
        lo, hi = np.full(m, -np.inf), np.full(m, np.inf)
        r = slice(0, nx)
        A[r, c["x1"]], A[r, c["u"]], A[r, c["w"]] = lcs.Ex, lcs.Fu, lcs.Fw
        lo[r] = hi[r] = lcs.e0 - lcs.Fx @ x0
        r = slice(nx, nx + nf)
        A[r, c["x1"]], A[r, c["w"]] = lcs.Yx, lcs.Yw
        lo[r] = -lcs.y0
        r = slice(nx + nf, nx + 2 * nf)
        A[r, c["w"]] = np.eye(nf)
        A[r, c["z"]] = -np.diag(ub[c["w"]])
        hi[r] = 0.0
        r = slice(nx + 2 * nf, nx + 3 * nf)
        A[r, c["x1"]], A[r, c["w"]] = lcs.Yx, lcs.Yw
        A[r, c["z"]] = np.diag(M)
        hi[r] = M - lcs.y0
        r = nx + 3 * nf
        A[r, c["x1"]], A[r, -1] = -g, 1.0
        lo[r] = hi[r] = -g @ cm.x_star
        A[r + 1:], lo[r + 1:], hi[r + 1:] = self._cuts, self._cut_lo, self._cut_hi
        return self._csr(A), lo, hi, lb, ub

    def _csr(self, A: np.ndarray) -> sp.csr_array:
        """``sp.csr_array(A)``, from the previous tick's nonzero pattern where ``A`` has the
        same one (the same count, all nonzero there): a gather instead of scipy's scan of the
        dense rows (~35 against ~250 us per tick)."""
        pat = self._pattern
        if pat is not None and np.count_nonzero(A) == pat[0].size:
            data = A[pat[0], pat[1]]
            if data.all():
                return sp.csr_array((data, pat[2].copy(), pat[3].copy()), shape=A.shape)
        out = sp.csr_array(A)
        r, c = np.nonzero(A)  # row-major, as CSR orders them
        self._pattern = (r, c, out.indices.copy(), out.indptr.copy())
        return out

    def _compile(self, x0, W, R, g) -> StandardForm:
        """The template: variables, the rows of ``x0`` and the cost, through ``Model``."""
        cm, nf = self.cm, self.nf
        A, lo, hi, lb, ub = self.rows(x0, g)
        mdl = Model("one-step", problem_class="contact")
        c = self.cols
        x1 = mdl.add_vars(cm.nx, lb=lb[c["x1"]], ub=ub[c["x1"]], name="x1")
        u = mdl.add_vars(cm.nu, lb=lb[c["u"]], ub=ub[c["u"]], name="u")
        w = mdl.add_vars(nf, lb=lb[c["w"]], ub=ub[c["w"]], name="w")
        z = mdl.add_vars(nf, kind="binary", name="z")
        s = mdl.add_vars(1, lb=lb[-1:], ub=ub[-1:], name="s")
        everything = vstack([x1, u, w, z, s])
        mdl.add(Constraint(A @ everything, lo, hi), name="one-step")
        mdl.add_cost_quadform(x1 - cm.x_star, W)
        mdl.add_cost_quadform(u - cm.u_star, R)
        mdl.add_cost_linear(s)
        std = mdl.compile()
        if std.n != self.n or (std.lb != lb).any() or (std.ub != ub).any():
            raise AssertionError("one-step MIQP: the compiled layout is not the rows' layout")
        return std

    def _check(self, x, W, R, g):
        cm = self.cm
        x = cm.check_state(x)
        W, R, g = (np.asarray(a, dtype=float) for a in (W, R, g))
        R = R.reshape(1, 1) if R.ndim == 0 else R
        for name, a, shape in (("W", W, (cm.nx, cm.nx)), ("R", R, (cm.nu, cm.nu)),
                               ("g", g, (cm.nx,))):
            if a.shape != shape:
                raise InputError(f"one-step MIQP: {name} has shape {a.shape}, expected {shape}")
            if not np.isfinite(a).all():
                raise InputError(f"one-step MIQP: {name} is not finite")
        return x, W, R, g

    def model(self, x, W, R, g) -> StandardForm:
        """The tick's compiled model: the template with the rows of ``x`` written in."""
        x, W, R, g = self._check(x, W, R, g)
        key = W.tobytes() + R.tobytes()
        if key != self._key:
            self.template, self._key, self.session = self._compile(x, W, R, g), key, None
            return self.template
        A, lo, hi, lb, ub = self.rows(x, g)
        return replace(self.template, A=A, lo=lo, hi=hi, lb=lb, ub=ub)

    def _simulated_start(self, std: StandardForm, x, g, u) -> np.ndarray | None:
        """One step of the LCS with input ``u`` (its LCP solution is a point of the tick's
        rows), or None where it is not one."""
        from contactmip.contact import ContactError, LCPFailure

        cm, c, lcs = self.cm, self.cols, self._lcs
        try:
            x1, w, _ = lcs.solve(x, u)
        except (LCPFailure, ContactError):
            return None
        point = np.empty(self.n)
        point[c["x1"]], point[c["u"]] = x1, u
        point[c["w"]], point[c["z"]] = canonical(lcs, w, lcs.gaps(x1, w))
        point[-1] = g @ (x1 - cm.x_star)
        # the re-check's own test (absolute residuals), so a start that becomes the answer passes it
        return point if max(std.residuals(point).values()) <= self.check_tol else None

    def _polish(self, std: StandardForm, x, g, res):
        """The answer's contact modes made exact at its input, when the search's point misses
        the re-check by its rounding (forces of ``z = 0`` pairs left at ``int_tol * w_max``):
        those forces set to 0 and the active pairs' forces moved by the least-norm change that
        zeroes their gaps again (the LCP's equations ``y_A = 0``). None unless the new point
        passes the re-check; an optimal answer whose repair lost the proven gap (a humanoid tick:
        1.2e-6 against 1e-6) keeps its bound and is "stalled"."""
        c, lcs, xs = self.cols, self._lcs, res.x
        # a rounding miss: at most int_tol times the binaries' largest row coefficient
        miss = self.session.settings.int_tol * abs(std.A[:, c["z"]]).max()
        if max(std.residuals(xs).values()) > max(miss, self.check_tol):
            return None
        u, active = xs[c["u"]], np.round(xs[c["z"]]) == 1
        Mq, q = lcs.lcp(x, u)
        w = np.where(active, xs[c["w"]], 0.0)
        if active.any():
            r = Mq[active] @ w + q[active]
            w[active] -= np.linalg.lstsq(Mq[np.ix_(active, active)], r, rcond=None)[0]
        x1 = lcs.free_state(x, u) + lcs.P @ w
        point = xs.copy()
        point[c["x1"]] = x1
        point[c["w"]], point[c["z"]] = canonical(lcs, w, lcs.gaps(x1, w))
        point[-1] = g @ (x1 - self.cm.x_star)
        if max(std.residuals(point).values()) > self.check_tol:
            return None
        return repaired(res, point, std.objective(point), self.gap)

    # -- a tick ----------------------------------------------------------------------------
    def solve(self, x, W, g, R) -> MIQPStep:
        """The tick at ``x`` with weights ``W``, ``R`` and linear term ``g`` (module doc)."""
        t0 = time.perf_counter()
        std = self.model(x, W, R, g)
        t1 = time.perf_counter()
        start = None
        if self.session is None:
            self.session = Session(std, {**SETTINGS, "point_tol": POINT_TOL,
                                         **(self.settings or {})})
            start = self._simulated_start(std, x, g, self.cm.u_star)
        elif self.start == "simulated" and self._u is not None:
            start = self._simulated_start(std, x, g, self._u)
        modes = None
        if self.mode_start and self._z is not None:
            modes = [self._z]  # the previous answer's contact modes, completed at this tick
        res = self.session.solve(std=std, gap=self.gap, time_limit=self.time_limit,
                                 warm_start=start, mode_starts=modes)
        if res.status == "error":
            # the Session's search ended unproven ("tree exhausted at gap ..."): the tick's
            # model solved afresh by bnb, from its answer, within what is left of the limit
            left = None if self.time_limit is None else self.time_limit - (time.perf_counter() - t1)
            if left is None or left > 0:
                again = solve(std, "bnb", gap=self.gap, time_limit=left, warm_start=res.x)
                if again.x is not None and (res.x is None or again.status == "optimal"
                                            or again.objective < res.objective):
                    res = again
        if start is not None and res.status != "infeasible":
            # the Session repairs a start's integers only after its root: a feasible start
            # cheaper than the search's incumbent (or where it found none) is the tick's answer
            cost = std.objective(start)
            if res.x is None or (cost < res.objective and
                                 max(std.residuals(start).values()) <= POINT_TOL):
                res = replace(res, x=start, objective=cost, backend_objective=cost)
        t2 = time.perf_counter()
        if res.x is None:
            if res.status == "infeasible":
                raise NoContactModeError(f"{self.cm.name}: the one-step MIQP is infeasible at "
                                         f"x = {np.round(std.lb[self.cols['x1']], 4).tolist()}"
                                         f"'s successor box ({res.message})")
            raise OneStepLimitError(f"{self.cm.name}: the one-step MIQP found no feasible input "
                                    f"within {self.time_limit} s (status {res.status}, "
                                    f"{res.nodes} nodes)")
        report = res.check(self.check_tol)
        if not report.ok:
            polished = self._polish(std, x, g, res)
            if polished is not None:
                res = polished
                report = res.check(self.check_tol)
        if not report.ok:
            raise OneStepLimitError(f"{self.cm.name}: the one-step MIQP's answer failed its "
                                    f"re-check against the tick's rows: "
                                    f"{', '.join(report.failures)}")
        c, xs = self.cols, res.x
        self._u = xs[c["u"]].copy()
        self._z = np.round(xs[c["z"]])
        times = {"linearise": self._lin_time, "update": t1 - t0 - self._lin_time,
                 "search": t2 - t1, "check": time.perf_counter() - t2}
        return MIQPStep(xs[c["u"]].copy(), res.objective, res.bound, res.status,
                        np.round(xs[c["z"]]).astype(np.int8), xs[c["w"]].copy(),
                        xs[c["x1"]].copy(), res.nodes, times)

