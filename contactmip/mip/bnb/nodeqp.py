"""Node relaxations: a convex QP per node, solved by an engine warm-started from the parent
(our sparse dual active-set engine, :mod:`.dualqp`, or DAQP), with a bound certified from the
engine's multipliers whatever their accuracy.

Columns split into Q (touched by P; P_QQ must be positive definite) and Z (zero cost, finite
bounds). For any multipliers ``lam`` (DAQP's convention: H x + f + [I; A]' lam = 0, positive on
upper, negative on lower sides) weak duality gives the closed-form lower bound

    g(lam) = min_{x_Q free} 0.5 x_Q' P_QQ x_Q + r_Q' x_Q + sum_{j in Z} min(r_j l_j, r_j u_j)
             - sum_i (lam_i^+ hi_i - lam_i^- lo_i) + const,   r = p + A' lam_rows (+ lam_Q),

with the Z boxes kept in the inner minimisation. The engine solves the QP with eps ||x_Z||^2 added
(stability), centred at the parent's solution and re-centred (proximal point steps) while
the primal-dual gap of the node exceeds the caller's tolerance; g is evaluated on the
unregularised problem, so the bound stays valid. A claim of infeasibility is accepted only
with a Farkas ray, the engine's or HiGHS's, that is re-checked here. Where the engine fails,
HiGHS's Farkas LP is asked, then the QP goes to Clarabel's interior point and, where that
fails, to HiGHS's QP solver; either answer's bound is g at its multipliers, so a second
method's inaccuracy never enters a bound.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..adapters import clarabel_settings, highs_lp, highs_qp, new_highs
from ..errors import BackendUnavailable, ModelError
from ..kernels import csr_parts
from ..standard import StandardForm
from .dualqp import SparseDualEngine
from .engine import ACTIVE, EQUALITY, LOWER, DaqpEngine, QPAnswer
from .kernels import (box_multipliers, centred_cost, dual_bound, farkas_margin,
                      first_certifying_ray, probe_ones,
                      fixed_column_shift, integral, move_multipliers, node_values)


class HighsCheck:
    """HiGHS as the second method: Farkas rays for infeasibility, and an exact QP fallback."""

    def __init__(self, P: sp.csc_array, p: np.ndarray, A: sp.csr_array, lo, hi):
        import highspy

        self.hs = highspy
        n = p.size
        zero = np.zeros(n)   # column bounds: each run sets the node's (_bounds)
        self.lp = self._highs(highs_lp(A, lo, hi, zero, zero))
        self.qp = self._highs(highs_qp(highs_lp(A, lo, hi, zero, zero, cost=p), P))
        self.n, self.inf = n, highspy.kHighsInf
        self.idx = np.arange(n, dtype=np.int32)

    def _highs(self, model):
        h = new_highs()
        # iteration caps (not time): a check that hits one answers "not optimal", which the
        # node solver treats as unresolved -- never as a proof
        h.setOptionValue("simplex_iteration_limit", 100_000)
        h.setOptionValue("qp_iteration_limit", 100_000)
        h.passModel(model)
        return h

    def limit(self, seconds: float) -> None:
        """Wall-clock cap of the next HiGHS runs (a run stopped by it answers "not optimal")."""
        for h in (self.lp, self.qp):
            h.setOptionValue("time_limit", float(max(seconds, 1e-3)))

    def _bounds(self, h, lb, ub):
        h.changeColsBounds(self.n, self.idx, np.where(np.isfinite(lb), lb, -self.inf),
                           np.where(np.isfinite(ub), ub, self.inf))

    def farkas(self, lb, ub) -> np.ndarray | None:
        """A dual ray of the node's feasibility LP, or None when HiGHS finds it feasible."""
        h = self.lp
        self._bounds(h, lb, ub)
        h.run()
        if h.getModelStatus() != self.hs.HighsModelStatus.kInfeasible:
            return None
        _, has, ray = h.getDualRay()
        return np.asarray(ray, dtype=float) if has else np.zeros(0)

    def solve_qp(self, lb, ub) -> QPAnswer:
        h = self.qp
        self._bounds(h, lb, ub)
        h.run()
        status = h.getModelStatus()
        if status == self.hs.HighsModelStatus.kInfeasible:
            return QPAnswer(-1, None, None, 0)
        if status != self.hs.HighsModelStatus.kOptimal:
            return QPAnswer(0, None, None, 0)
        s = h.getSolution()
        lam = -np.concatenate([np.asarray(s.col_dual), np.asarray(s.row_dual)])
        return QPAnswer(1, np.asarray(s.col_value), lam, int(h.getInfo().qp_iteration_count))


# the node QP's methods after the engine, in order: Clarabel first, since HiGHS's QP solver had
# spent 29 of 30 s on 5 cart-pole nodes that Clarabel solves in ~10 ms each, and had failed on
# others (docs/tuning.md, "bnb: the second method of a node QP")
QP_METHODS = ("clarabel", "highs")


class ClarabelQP:
    """Clarabel as a second method: the node QP by an interior point, for the nodes the engine
    fails on. Its answer's multipliers are returned in the node solver's convention (positive
    on upper, negative on lower sides), for the dual function."""

    def __init__(self, P: sp.csc_array, p: np.ndarray, A: sp.csr_array, lo, hi, tol: float = 1e-9):
        self.P, self.p, self.A = sp.triu(P, format="csc"), p, sp.csr_array(A)
        self.lo, self.hi, self.tol = lo, hi, tol
        self.eq = np.isfinite(lo) & (lo == hi)
        self.time_limit = np.inf

    def limit(self, seconds: float) -> None:
        self.time_limit = float(max(seconds, 1e-3))

    def solve_qp(self, lb, ub) -> QPAnswer:
        """min 0.5 x'P x + p.x over the rows and the box [lb, ub] (flag 1: Clarabel's answer,
        solved or almost; 0: anything else). Equality rows and fixed columns are its zero cone,
        every finite other side a row of its nonnegative cone."""
        n, m = self.p.size, self.lo.size
        I = sp.identity(n, format="csr")
        fixed = lb == ub
        up_r, lo_r = ~self.eq & np.isfinite(self.hi), ~self.eq & np.isfinite(self.lo)
        up_c, lo_c = ~fixed & np.isfinite(ub), ~fixed & np.isfinite(lb)
        blocks = [(self.A[self.eq], self.hi[self.eq]), (I[fixed], ub[fixed]),
                  (self.A[up_r], self.hi[up_r]), (-self.A[lo_r], -self.lo[lo_r]),
                  (I[up_c], ub[up_c]), (-I[lo_c], -lb[lo_c])]
        M = sp.vstack([b[0] for b in blocks], format="csc")
        b = np.concatenate([b[1] for b in blocks])
        n_zero = int(self.eq.sum() + fixed.sum())
        s = clarabel_settings(self.tol)
        s.time_limit = self.time_limit
        sol = clarabel.DefaultSolver(self.P, self.p, M, b, [clarabel.ZeroConeT(n_zero),
                                     clarabel.NonnegativeConeT(b.size - n_zero)], s).solve()
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            return QPAnswer(0, None, None, int(sol.iterations))
        z = np.asarray(sol.z)
        lam = np.zeros(n + m)
        at = 0
        # P x + p + M' z = 0: a block's z enters its row's (column's) multiplier with its sign
        for (rows, sign, offset) in ((self.eq, 1.0, n), (fixed, 1.0, 0), (up_r, 1.0, n),
                                     (lo_r, -1.0, n), (up_c, 1.0, 0), (lo_c, -1.0, 0)):
            idx = np.flatnonzero(rows)
            lam[offset + idx] += sign * z[at: at + idx.size]
            at += idx.size
        return QPAnswer(1, np.asarray(sol.x), lam, int(sol.iterations))


@dataclass
class ActiveSet:
    """A node's final working set (as multipliers), to warm-start its children when the
    engine's own state cannot be used."""

    lam: np.ndarray
    state: tuple | None = None  # the engine's snapshot of it (engines that have one)


@dataclass
class NodeSolution:
    """A node's outcome: ``status`` optimal | infeasible (certified) | unresolved | cutoff (a
    certified bound at or above the caller's cutoff from a solve stopped there: no point)."""

    status: str
    bound: float  # certified lower bound on the node (inf when certified infeasible)
    x: np.ndarray | None
    sense: ActiveSet | None  # active set to warm-start the children
    method: str  # engine | engine-ray | highs-qp | farkas | none


class NodeSolver:
    """Solves node relaxations of one StandardForm for column boxes [lb, ub]."""

    def __init__(self, std: StandardForm, eps: float = 1e-2, engine=None,
                 qp_engine: str = "auto", int_tol: float = 1e-5, ray_cache: int = 0,
                 restore_states: bool = False, eps_width: float = 0.0,
                 engine_iterations: int | None = None, cutoff_stop: float | None = None):
        if std.cones:
            raise BackendUnavailable("bnb: second-order cones are not supported (QP relaxations only)")
        P, p, const = std.qp()
        self.n, self.m = std.n, std.m
        self.p, self.const = p, const
        Pd = P.toarray()
        touched = (np.abs(Pd) > 0).any(axis=0)
        self.Q, self.Z = np.flatnonzero(touched), np.flatnonzero(~touched)
        self.PQQ = Pd[np.ix_(self.Q, self.Q)]
        try:
            self.chol = sla.cho_factor(self.PQQ, lower=True) if self.Q.size else None
        except np.linalg.LinAlgError as err:
            raise BackendUnavailable(
                "bnb: the cost is not strictly convex on the columns it touches (P_QQ not positive "
                "definite); use scip") from err
        if self.Q.size:
            d = np.diag(self.chol[0])
            if d.min() ** 2 < 1e-12 * d.max() ** 2:
                raise BackendUnavailable(f"bnb: P_QQ is nearly singular (condition ~{(d.max() / d.min()) ** 2:.1e}); use scip")
        self.PQQ_inv = np.zeros((0, 0))
        if self.Q.size:
            # P^-1 = L^-T L^-1 from LAPACK's triangular inverse: cho_solve against I (dpotrs)
            # took ~16 ms for 33 columns here (the one-step controller's; a cold tick's 20 %),
            # this ~25 us
            Linv = sla.lapack.dtrtri(np.tril(self.chol[0]), lower=1)[0]
            inv = Linv.T @ Linv
            self.PQQ_inv = np.ascontiguousarray(0.5 * (inv + inv.T))
        # the dual function's multipliers: the Q columns' bounds, then the rows
        self.g_index = np.concatenate([self.Q, self.n + np.arange(self.m)])
        self._box_mu, self._box_lam = np.zeros(self.Q.size), np.zeros(self.n + self.m)
        self._rows(std.A, std.lo, std.hi)
        self.eps = eps
        # certified rays (row multipliers), the latest hit first
        self.ray_cache, self._ray_count = int(ray_cache), 0
        self._rays = np.zeros((max(self.ray_cache, 1), self.m))
        self.ints, self.int_tol = np.flatnonzero(std.integer), int_tol
        self.std = std
        self._cost = (*csr_parts(std.F), std.g, std.w, std.q, float(std.c0))  # for node_values
        bad = self.Z[~(np.isfinite(std.lb[self.Z]) & np.isfinite(std.ub[self.Z]))]
        if bad.size:
            raise BackendUnavailable(
                f"bnb: zero-cost column {std.names(int(bad[0]))} has an infinite bound (the node "
                "bound needs finite boxes on columns outside the cost); give it bounds or use scip")
        H = Pd.copy()
        # the proximal weight per Z column: eps, divided by (width / eps_width)^2 where a
        # column's box is wider than eps_width (0: eps on every column)
        width = std.ub[self.Z] - std.lb[self.Z]
        self.eps_Z = np.full(self.Z.size, float(eps))
        if eps_width > 0:
            self.eps_Z /= np.maximum(1.0, width / eps_width) ** 2
        H[self.Z, self.Z] += self.eps_Z
        # the engine's rows: A_engine x in [lo - shift, hi - shift] (set_rows); the entries
        # where A_engine differs from the rows, to correct the engine's multipliers
        self._A_engine, self._lo_engine, self._hi_engine = self._csr, self.lo, self.hi
        self._moved, self._moved_count = np.empty((3, self._csr[1].size)), 0
        bl = np.concatenate([std.lb, self.lo])
        bu = np.concatenate([std.ub, self.hi])
        sense = np.concatenate([np.where(std.lb == std.ub, EQUALITY, 0).astype(np.int32),
                                self.row_sense])
        if engine is None:
            if qp_engine == "auto":  # docs/tuning.md, "bnb search settings"
                qp_engine = "sparse" if self.n >= 40 else "daqp"
            engines = {"sparse": SparseDualEngine, "daqp": DaqpEngine}
            if qp_engine not in engines:
                raise ModelError(f"bnb: qp_engine must be one of {sorted(engines)}, not {qp_engine!r}")
            A = self._A_sparse if qp_engine == "sparse" else self.A    # DAQP reads dense rows
            cap = None if engine_iterations is None else {"iter_limit": int(engine_iterations)}
            engine = engines[qp_engine](H, p, A, bl, bu, sense, cap)
        self.engine = engine
        # the engine's stop for a node pruned at the cutoff: this share of 1 + |cutoff| above
        # it (None: off; the sparse engine only)
        self.cutoff_stop = cutoff_stop if isinstance(engine, SparseDualEngine) else None
        self._bl = self._bu = None  # reused side buffers of the sparse engine (DAQP: new arrays)
        if isinstance(engine, SparseDualEngine):
            self._bl, self._bu = np.empty(self.n + self.m), np.empty(self.n + self.m)
        self._sides_of = None  # the row sides now in _bl / _bu
        self._warm = False  # the engine holds the working set of a successful solve
        # the ActiveSet whose snapshot is the engine's state now; a node whose parent's is
        # another restores it (engines with snapshot / restore)
        self._current = None
        self.restore_states = restore_states and hasattr(self.engine, "restore")
        # the search's deadline: after it, no re-centring and HiGHS gets only the time left
        self.deadline = np.inf
        self.now = time.perf_counter  # the search's clock (Settings.clock), which the deadline is on
        # mean seconds per engine iteration, to cap solves by the deadline (not the slowest one
        # seen: docs/tuning.md, "One-step controller: mode rows"); the first solve is not
        # counted (it may load or compile the engine's kernels: seconds in a fresh checkout)
        self._per_iteration, self._solves, self._timed = 0.0, 0, [0.0, 0]
        self.stats = {"qp": 0, "qp_time": 0.0, "qp_iterations": 0, "qp_infeasible": 0,
                      "qp_ray_certified": 0, "ray_cache_hits": 0, "qp_fail": 0, "farkas": 0, "farkas_time": 0.0, "farkas_certified": 0,
                      "highs_qp": 0, "highs_qp_time": 0.0, "clarabel_qp": 0,
                      "clarabel_qp_time": 0.0, "unresolved": 0, "refinements": 0,
                      "cutoff_stops": 0, "cutoff_resumed": 0}

    def _rows(self, A: sp.csr_array, lo: np.ndarray, hi: np.ndarray, eq=None) -> None:
        """Take rows ``lo <= A x <= hi`` (``eq``: their equality mask, when known)."""
        self._A_sparse = A
        self._csr = csr_parts(A)
        self._A_dense = None
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        if eq is None:
            eq = np.isfinite(self.lo) & (self.lo == self.hi)
            self.row_sense = np.where(eq, EQUALITY, 0).astype(np.int32)
            self.row_eq = eq
        self._check = self._clarabel = None

    @property
    def A(self) -> np.ndarray:
        """The rows as a dense array (DAQP's and the least-squares multipliers' input), made on
        first use after each change of rows."""
        if self._A_dense is None:
            self._A_dense = self._A_sparse.toarray()
        return self._A_dense

    def set_rows(self, A: sp.csr_array, lo: np.ndarray, hi: np.ndarray, lb: np.ndarray,
                 ub: np.ndarray) -> bool:
        """New row values of the same shape and equality pattern (a controller tick), for
        column boxes inside [lb, ub]: the engine is updated in place and keeps its working set
        as the warm start. Returns False (nothing changed) when the equality rows differ; the
        caller rebuilds then. When the new rows differ from the engine's only in columns fixed
        by lb == ub (a tick's state re-linearised: the one-step cart-pole's pendulum
        coefficient), the engine keeps its rows and takes row sides shifted by
        (A - A_engine)[:, fixed] x_fixed instead: the same feasible set, without DAQP's
        refactoring of new rows."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        eq = np.isfinite(lo) & (lo == hi)
        if A.shape != self._A_sparse.shape or eq.tobytes() != self.row_eq.tobytes():
            return False
        self._rows(A, lo, hi, eq)  # the same equality rows, so the same row senses
        shift = np.empty(self.m)
        count = fixed_column_shift(*self._csr, *self._A_engine, np.asarray(lb, float),
                                   np.asarray(ub, float), shift, self._moved)
        if count > 0:
            self._lo_engine, self._hi_engine = self.lo - shift, self.hi - shift
            self._moved_count = count
            return True
        if count < 0:  # (the sparse engine reads the CSR rows, DAQP dense ones)
            self.engine.set_rows(self._A_sparse if isinstance(self.engine, SparseDualEngine)
                                 else self.A)
            self._A_engine = self._csr
            self._moved = np.empty((3, self._csr[1].size))
        self._lo_engine, self._hi_engine = self.lo, self.hi
        self._moved_count = 0
        return True

    @property
    def check(self) -> HighsCheck:
        """HiGHS models, built on the first doubtful answer (most solves never need them)."""
        if self._check is None:
            self._check = HighsCheck(self.std.qp()[0], self.p, self._A_sparse, self.lo, self.hi)
        return self._check

    def bound(self, lam: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float:
        """The Lagrangian dual function at ``lam`` (any values): a valid lower bound. The
        multipliers taken are those of the rows and of the Q columns' bounds (module doc)."""
        return dual_bound(np.asarray(lam, dtype=float)[self.g_index], self.p, self.const,
                          *self._csr, self.Q, self.Z, lb, ub, self.lo, self.hi, self.PQQ,
                          self.PQQ_inv)

    def stationary_multipliers(self, x: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                               tol: float = 1e-7) -> np.ndarray:
        """Multipliers (DAQP's convention) of the sides active at ``x`` that best satisfy
        stationarity P x + p + mu + A' lam = 0 on the Q columns and the Z columns strictly
        inside their boxes, by least squares. A solver's multipliers that leave r_j != 0 on a
        free Z column lose |r_j| times its box width in the dual bound; these do not, so the
        caller keeps the better of the two (both are valid bounds)."""
        P = self.std.qp()[0]
        Ax = self._A_sparse @ x
        scale = tol * (1.0 + np.abs(Ax))
        rows = np.flatnonzero((np.abs(Ax - self.hi) <= scale) | (np.abs(Ax - self.lo) <= scale))
        atQ = self.Q[(x[self.Q] <= lb[self.Q] + tol) | (x[self.Q] >= ub[self.Q] - tol)]
        freeZ = self.Z[(x[self.Z] > lb[self.Z] + tol) & (x[self.Z] < ub[self.Z] - tol)]
        cols = np.concatenate([self.Q, freeZ])
        bounds = (cols[:, None] == atQ[None, :]).astype(float)  # mu_j enters column j only
        M = np.concatenate([bounds, self.A[np.ix_(rows, cols)].T], axis=1)
        g = -(P @ x + self.p)[cols]
        y = np.linalg.lstsq(M, g, rcond=None)[0] if M.size else np.zeros(0)
        lam = np.zeros(self.n + self.m)
        lam[atQ] = y[:atQ.size]
        lam[self.n + rows] = y[atQ.size:]
        return lam

    def box_bound(self, lb: np.ndarray, ub: np.ndarray, sweeps: int = 3) -> float:
        """A lower bound of the node from its box alone, before any QP: the dual function
        with multipliers on the cost's (Q) columns' bounds only (``kernels.box_multipliers``),
        i.e. the cost's minimum over the box as far as a few coordinate sweeps get; certified
        as :meth:`bound` is. It prunes nodes whose propagated box moved a costed column (a
        joint pinned at its limit) far from the cost's centre."""
        mu = self._box_mu
        box_multipliers(self.PQQ_inv, self.p, self.Q, lb, ub, sweeps, mu)
        lam = self._box_lam
        lam[self.Q] = mu
        return dual_bound(lam[self.g_index], self.p, self.const, *self._csr, self.Q, self.Z, lb,
                          ub, self.lo, self.hi, self.PQQ, self.PQQ_inv)

    def probe_ones(self, prop, cols: np.ndarray, lb: np.ndarray, ub: np.ndarray, integer,
                   rounds: int, sweeps: int = 3) -> np.ndarray:
        """:meth:`box_bound` of the box with each of ``cols`` set to 1 and propagated by
        ``prop`` (a ``tighten.Propagator`` of the same rows), in one compiled loop; inf where
        propagation proves that side infeasible."""
        out = np.empty(cols.size)
        probe_ones(prop.indptr, prop.indices, prop.data, prop.lo, prop.hi, np.asarray(lb, float),
                   np.asarray(ub, float), np.asarray(integer, bool), int(rounds), 1e-9,
                   np.asarray(cols, np.int64), self.p, self.const, *self._csr, self.lo, self.hi,
                   self.Q, self.Z, self.PQQ, self.PQQ_inv, sweeps, out)
        return out

    def farkas_bound(self, ray: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float:
        """Certify a dual ray (the engine's or HiGHS's, either sign): inf when the node is proven
        infeasible. A certified ray is kept (oriented) for :meth:`known_ray`."""
        if ray.size != self.m or not np.isfinite(ray).all():
            return -np.inf
        for y in (ray, -ray):  # min over the box of (A' y).x must exceed the rows' support
            slack, scale = farkas_margin(*self._csr, y, self.lo, self.hi, lb, ub)
            if slack > 1e-9 * (1.0 + scale):
                if self.ray_cache:  # kept, latest first
                    k = min(self._ray_count, self.ray_cache - 1)
                    self._rays[1:k + 1] = self._rays[:k]
                    self._rays[0] = y
                    self._ray_count = k + 1
                return np.inf
        return -np.inf

    def known_ray(self, lb: np.ndarray, ub: np.ndarray) -> bool:
        """Whether one of the last ``ray_cache`` certified rays proves the box ``[lb, ub]``
        infeasible for the current rows (each re-checked exactly as :meth:`farkas_bound` does;
        sibling nodes and the next tick's often share one), before any QP is solved."""
        i = first_certifying_ray(*self._csr, self._rays, self._ray_count, self.lo, self.hi, lb, ub)
        if i < 0:
            return False
        if i:  # the hit goes first
            y = self._rays[i].copy()
            self._rays[1:i + 1] = self._rays[:i]
            self._rays[0] = y
        self.stats["ray_cache_hits"] += 1
        return True

    def _integral(self, x: np.ndarray) -> bool:
        return integral(x, self.ints, self.int_tol)

    def _sense(self, active: ActiveSet | None, fixed: np.ndarray) -> np.ndarray:
        """Constraint states (DAQP's bits): the active sides, equalities, fixed columns."""
        if active is None:
            sense = np.concatenate([np.zeros(self.n, dtype=np.int32), self.row_sense])
        else:
            lam = active.lam
            sense = np.where(lam > 0, ACTIVE, np.where(lam < 0, ACTIVE | LOWER, 0)).astype(np.int32)
            sense[self.n:][self.row_eq] = EQUALITY
        sense[:self.n][fixed] = EQUALITY
        return sense

    def solve(self, lb: np.ndarray, ub: np.ndarray, active: ActiveSet | None,
              center: np.ndarray | None = None, tol: float = np.inf,
              refine: int = 3, cutoff: float = -np.inf) -> NodeSolution:
        """Solve one node; every returned bound and infeasibility is certified. ``active``: the
        parent's working set (None: cold). The proximal term is centred at ``center`` (e.g.
        the parent's solution) and re-centred up to ``refine`` times while primal value -
        bound > ``tol`` and a tighter bound can change the caller's decision: the point is
        integral (the node may close) or its value reaches ``cutoff`` (it may be pruned). A
        fractional node below the cutoff is branched whatever its bound, so it is not refined.
        With ``cutoff_stop`` the sparse engine ends at the first dual iterate past the cutoff:
        status "cutoff" with that iterate's certified bound and no point."""
        st = self.stats
        if self._ray_count and self.known_ray(lb, ub):
            return NodeSolution("infeasible", np.inf, None, None, "known-ray")
        if self._bl is None:
            bl = np.concatenate([lb, self._lo_engine])
            bu = np.concatenate([ub, self._hi_engine])
        else:  # the sparse engine reads them within its solve only
            bl, bu = self._bl, self._bu
            if self._sides_of is not self._lo_engine:
                bl[self.n:], bu[self.n:] = self._lo_engine, self._hi_engine
                self._sides_of = self._lo_engine
            bl[:self.n], bu[:self.n] = lb, ub
        # warm start from the engine's own state -- the previous solve's working set, usually a
        # sibling's or the parent's, a few bounds away -- without refactorising it
        # (docs/tuning.md, "bnb node QP engines")
        if active is not None and active is not self._current and active.state is not None \
                and self.restore_states and self.engine.restore(active.state):
            sense = None  # the parent's own factor (docs/tuning.md, "One-step controller: tick costs")
        else:
            sense = None if active is not None and self._warm else self._sense(active, lb == ub)
        self._current = None
        f = self.p.copy()
        last = None
        for it in range(refine + 1):
            prox = 0.0
            if center is not None:
                prox = centred_cost(self.p, self.Z, self.eps_Z, center, lb, ub, f)
            # a node that is pruned once its bound reaches the cutoff: the engine may stop at
            # the first dual iterate whose (regularised) objective is there; its multipliers'
            # dual function is the certificate, else the solve goes on (docs/tuning.md,
            # "One-step controller: tick costs")
            stop = np.inf
            if self.cutoff_stop is not None and cutoff > -np.inf:
                stop = cutoff + self.cutoff_stop * (1.0 + abs(cutoff)) - self.const - prox
            ans = self._engine_solve(f, bl, bu, sense, stop)
            if ans.flag == 2:
                lam = ans.lam if not self._moved_count else \
                    move_multipliers(ans.lam, self.n, self._moved, self._moved_count)
                b = self.bound(lam, lb, ub)
                self._warm = True  # the engine holds a dual feasible working set
                if b >= cutoff:
                    st["cutoff_stops"] += 1
                    b = b if last is None else max(b, last.bound)
                    return NodeSolution("cutoff", b, None, None, "engine-cutoff")
                st["cutoff_resumed"] += 1
                ans = self._engine_solve(f, bl, bu, None, np.inf)
            ok = ans.flag == 1 and ans.x is not None and ans.lam is not None
            if ok:  # the point clipped to the box, the dual bound and the cost, in one call
                x = np.empty(self.n)
                lam = ans.lam if not self._moved_count else \
                    move_multipliers(ans.lam, self.n, self._moved, self._moved_count)
                ok, b, value = node_values(lam, self.g_index, self.p, self.const, *self._csr,
                                           self.Q, self.Z, lb, ub, self.lo, self.hi, self.PQQ,
                                           self.PQQ_inv, *self._cost, ans.x, x)
            self._warm = ok or ans.flag == -1  # an infeasible answer leaves a usable working set
            if not ok:
                break
            sense = None  # re-centred solves continue from this working set
            if last is not None and last.bound > b:  # keep the better certified bound
                b = last.bound
            last = NodeSolution("optimal", b, x, ActiveSet(ans.lam), "engine")
            # done: converged, out of re-centrings or time, a fractional point below the cutoff
            # (it is branched whatever its bound), or a bound already at the cutoff (pruned)
            if it == refine or value - b <= tol or -np.inf < cutoff <= b or \
                    (value < cutoff and not self._integral(x)) or self.now() >= self.deadline:
                if self.restore_states:
                    last.sense.state = self.engine.snapshot()
                    self._current = last.sense
                return last
            st["refinements"] += 1
            center = x
        if last is not None:  # a re-centred solve failed: the previous answer stands
            return last  # (its snapshot, if any, is not the engine's state now)
        if ans.flag == -1:
            st["qp_infeasible"] += 1
            if ans.ray is not None and self.farkas_bound(ans.ray, lb, ub) == np.inf:
                st["qp_ray_certified"] += 1
                return NodeSolution("infeasible", np.inf, None, None, "engine-ray")
        else:
            st["qp_fail"] += 1
        return self.second_opinion(lb, ub)

    def _engine_solve(self, f, bl, bu, sense, stop: float) -> QPAnswer:
        """One engine solve (``stop``: the sparse engine's dual objective stop), capped by the
        deadline, with its counts and timing."""
        st = self.stats
        t0 = self.now()
        if self.deadline < np.inf and self._per_iteration > 0:  # stop a long solve in time
            self.engine.limit_iterations(int((self.deadline - t0) / self._per_iteration) + 1)
        ans = self.engine.solve(f, bl, bu, sense) if stop == np.inf else \
            self.engine.solve(f, bl, bu, sense, stop)
        dt = self.now() - t0
        st["qp"] += 1
        st["qp_time"] += dt
        st["qp_iterations"] += ans.iterations
        self._solves += 1
        if self._solves > 1:
            self._timed[0] += dt
            self._timed[1] += max(ans.iterations, 1)
            self._per_iteration = self._timed[0] / self._timed[1]
        return ans

    def solve_tight(self, lb, ub, active, center, tol: float, primal_tol: float = 1e-10):
        """:meth:`solve` with the engine's primal tolerance at ``primal_tol`` (engines that
        have one; None otherwise): a point whose rows hold to rounding, not to the engine's
        scaled tolerance."""
        eng = self.engine
        if not hasattr(eng, "primal_tol"):
            return None
        old, eng.primal_tol = eng.primal_tol, primal_tol
        try:
            return self.solve(lb, ub, active, center, tol)
        finally:
            eng.primal_tol = old

    def _clarabel_qp(self, lb, ub, deadline: float) -> QPAnswer:
        """Clarabel's answer for the box, within the time to ``deadline``, counted in the stats."""
        t0 = self.now()
        if self._clarabel is None:
            self._clarabel = ClarabelQP(self.std.qp()[0], self.p, self._A_sparse, self.lo, self.hi)
        self._clarabel.limit(deadline - t0)
        ans = self._clarabel.solve_qp(lb, ub)
        self.stats["clarabel_qp"] += 1
        self.stats["clarabel_qp_time"] += self.now() - t0
        return ans

    def clarabel_bound(self, lb, ub, deadline: float = np.inf) -> float:
        """The dual function at Clarabel's multipliers for the box (-inf where it fails)."""
        if self.now() >= deadline:
            return -np.inf
        ans = self._clarabel_qp(lb, ub, deadline)
        if ans.flag != 1 or not np.isfinite(ans.lam).all():
            return -np.inf
        return self.bound(ans.lam, lb, ub)

    def second_opinion(self, lb, ub, feasible: bool = False) -> NodeSolution:
        """A checked HiGHS Farkas ray, else the node QP by the methods of :data:`QP_METHODS`
        in turn, the first answer with a finite dual-function bound kept (``feasible``: the
        caller holds a verified point of the box, so no Farkas LP)."""
        st = self.stats
        t0 = self.now()
        if t0 >= self.deadline:  # out of time: unresolved, so the node is kept, never pruned
            st["unresolved"] += 1
            return NodeSolution("unresolved", -np.inf, None, None, "none")
        if not feasible:
            self.check.limit(self.deadline - t0)
            ray = self.check.farkas(lb, ub)
            st["farkas"] += 1
            st["farkas_time"] += self.now() - t0
            if ray is not None and self.farkas_bound(ray, lb, ub) == np.inf:
                st["farkas_certified"] += 1
                return NodeSolution("infeasible", np.inf, None, None, "farkas")
        for method in QP_METHODS:
            t0 = self.now()
            if t0 >= self.deadline:
                break
            if method == "highs":
                self.check.limit(self.deadline - t0)
                ans = self.check.solve_qp(lb, ub)
                st["highs_qp"] += 1
                st["highs_qp_time"] += self.now() - t0
            else:
                ans = self._clarabel_qp(lb, ub, self.deadline)
            if ans.flag != 1 or not (np.isfinite(ans.x).all() and np.isfinite(ans.lam).all()):
                continue
            x = np.clip(ans.x, lb, ub)
            b = self.bound(ans.lam, lb, ub)
            if method == "highs":  # a vertex answer: its active sides' least-squares multipliers too
                b = max(b, self.bound(self.stationary_multipliers(x, lb, ub), lb, ub))
            if b > -np.inf:
                return NodeSolution("optimal", b, x, None, f"{method}-qp")
        st["unresolved"] += 1
        return NodeSolution("unresolved", -np.inf, None, None, "none")
