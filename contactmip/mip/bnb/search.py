"""The branch-and-bound loop: best-bound node selection with plunging dives, reliability
branching on certified node bounds, rounding + QP repair and a warm-start neighbourhood search.

Every pruning decision uses a certified bound (:mod:`.nodeqp`) and every incumbent is re-checked
against the model's residuals, so a time limit returns a valid [bound, objective] pair.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from contactmip.outcome import relative_gap

from ..errors import ModelError
from ..standard import StandardForm
from ..tighten import InfeasibleBounds, Propagator
from ..warmstart import WarmStart, completed
from .branching import PseudoCosts
from .heuristics import neighbourhood, round_and_repair, verified
from .nodeqp import NodeSolver
from .root_presolve import presolve
from .tree import Node, Tree

# time_limit counts wall-clock seconds, or this process's CPU seconds (load-independent samples)
CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}
LEAF_REFINE = 50  # re-centrings of a leaf whose bound is loose (as for a completed warm start)
MODE_REFINE = 3  # re-centrings of a mode start's completion (a point, not a bound, is wanted)


@dataclass
class Settings:
    """Tuning knobs of the search; each default's measurement is in docs/tuning.md ("bnb
    search settings")."""

    eps: float = 1e-2  # proximal weight on zero-cost columns in the node QP
    eps_width: float = 0.0  # columns wider than this get eps / (width / eps_width)^2 (0: off)
    qp_engine: str = "auto"  # node QPs: "sparse" (.dualqp), "daqp", "auto" (DAQP below 40 columns)
    presolve: bool = True  # root presolve (.root_presolve)
    presolve_rounds: int = 20  # propagation rounds at the root (one horizon step each)
    reliability: int = 1  # pseudo-cost samples per side before a candidate is trusted
    strong_candidates: int = 8  # unreliable candidates strong-branched per node
    strong_depth: int = 5  # deepest node that strong-branches (10**6: near-equilibrium states)
    strong_reductions: bool = True  # a candidate with one side cut off fixes the node to the other
    root_strong_candidates: int | None = None  # at the root (None: strong_candidates)
    heuristic_every: int = 100  # rounding + QP repair every k nodes (and at the root)
    neighbourhood_nodes: int = 0  # node budget of the warm-start neighbourhood search (0: off)
    plunge: float = 0.25  # dive while the child's bound is within this share of the gap
    refine_share: float = 0.1  # node solves are re-centred until their gap is this share of gap
    propagate: int = 3  # rounds of bound propagation at each node (0: off)
    ray_cache: int = 0  # certified infeasibility rays kept and tried on each node before its QP
    box_bound: bool = False  # a node whose box alone bounds it past the cutoff gets no QP
    probe_box: bool = False  # root probing of each binary's 1 side by propagation + box bound
    engine_iterations: int | None = None  # the node QP engine's iteration cap (None: its own)
    restore_states: bool = False  # a node's QP starts from its parent's saved engine factor
    cutoff_stop: float | None = None  # node QPs stop at a dual objective this share past the cutoff
    root_cutoff: bool = False  # the root's QP is given the starts' cutoff, as a node's is
    root_clarabel: bool = True  # the root's bound also from Clarabel's multipliers (certified)
    int_tol: float = 1e-5
    point_tol: float = np.inf  # incumbents' largest absolute violation (also relative 1e-6)
    abs_gap: float = 1e-6
    node_limit: int | None = 1_000_000  # a cap, so a run without a time limit always ends
    clock: str = "wall"  # what time_limit and the search's times count: "wall" or "cpu" (process)

    def __post_init__(self):
        if self.clock not in CLOCKS:
            raise ModelError(f"bnb clock must be one of {sorted(CLOCKS)}, not {self.clock!r}")

    @classmethod
    def from_dict(cls, values: dict) -> "Settings":
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ModelError(f"unknown bnb settings {sorted(unknown)}; known: {sorted(known)}")
        return cls(**values)


def integers_given(std: StandardForm, ws: WarmStart) -> np.ndarray | None:
    """A partial warm start as a full vector (0 where not given), if it gives every integer."""
    x = np.zeros(std.n)
    given = np.zeros(std.n, dtype=bool)
    x[ws.cols], given[ws.cols] = ws.vals, True
    return x if given[std.integer].all() else None


@dataclass
class SearchOutcome:
    """What one ``Search.run`` proved (a back-end makes a :class:`~contactmip.mip.Result` of it)."""

    status: str
    x: np.ndarray | None
    objective: float
    bound: float
    nodes: int
    trace: list
    message: str
    stats: dict = field(default_factory=dict)


class Search:
    """The search over one MIQP structure. Each :meth:`run` searches afresh for the bounds it is
    given; what carries from run to run (a :class:`~contactmip.mip.bnb.session.Session`'s
    ticks) is set up here: the propagator of the rows, the pseudo-costs, the node solver (built
    by the first run, on its presolved box) with its engine's working set, and the last root's
    active set."""

    def __init__(self, std: StandardForm, settings: Settings | None = None, engine=None):
        self.std = std
        self.cfg = settings or Settings()
        self.now = CLOCKS[self.cfg.clock]
        self.ints = np.flatnonzero(std.integer)
        self.engine = engine
        self.pc = PseudoCosts(self.ints.size, self.cfg.reliability)
        self.prop = Propagator(std.A, std.lo, std.hi)  # root presolve's and every node's
        P, _, _ = std.qp()
        self._cost_free = ~(np.bincount(P.indices, np.abs(P.data) > 0, std.n) > 0) & (std.q == 0)
        self.solver: NodeSolver | None = None
        self.lb, self.ub = std.lb, std.ub          # the presolved box of the current run
        self._root_x: np.ndarray | None = None      # the current run's root relaxation point
        self._root_sense = None                    # the last root's active set (a re-run's start)
        self._root_bound = -np.inf
        self._pending_neighbourhood = False
        self.nodes = 0
        self.stats = {"heuristic_time": 0.0, "heuristic_found": 0, "strong_solves": 0,
                      "presolve_fixed": 0, "dead_fixed": 0, "unresolved_leaves": 0,
                      "neighbourhood_nodes": 0, "propagate_time": 0.0, "propagate_pruned": 0,
                      "strong_reductions": 0, "tight_leaves": 0, "mode_starts_found": 0, "box_pruned": 0, "probe_fixed": 0, "end": "", "end_depth": -1, "open_nodes": 0,
                      "setup_time": 0.0}  # the node solver's construction (first run only)

    # -- set-up ---------------------------------------------------------------------------
    def rebind(self, std: StandardForm) -> bool:
        """Take ``std``'s rows and bounds in place of the current ones (same shape, integers
        and cost: a controller tick whose linearisation moved); False when the node solver
        cannot be updated in place (the equality pattern changed, or a zero-cost column lost
        a finite bound), and then nothing is changed."""
        if self.solver is not None:
            Z = self.solver.Z
            if not np.isfinite(std.lb[Z] + std.ub[Z]).all():  # both sides of every Z box
                return False
            if not self.solver.set_rows(std.A, std.lo, std.hi, std.lb, std.ub):
                return False
        self.prop.set_rows(std.A, std.lo, std.hi)
        self.std = std
        return True

    def _reset_run(self) -> None:
        """Zero the counters of a run (nodes, stats, the node solver's stats)."""
        self.nodes = 0
        self.stats = {**dict.fromkeys(self.stats, 0), "end": "", "end_depth": -1}
        self.stats["warm_start_cost"] = np.nan        # a partial warm start's, once completed
        if self.solver is not None:
            self.solver.stats = dict.fromkeys(self.solver.stats, 0)

    def _setup(self, lb: np.ndarray, ub: np.ndarray) -> str:
        """Presolve the box (and, on the first run, build the node solver on it); returns a
        message when presolve proves infeasibility."""
        std = self.std
        if self.cfg.presolve:
            try:
                pre = presolve(std, lb, ub, self.prop, self._cost_free, self.cfg.presolve_rounds)
            except InfeasibleBounds as err:
                return str(err)
            lb, ub = pre.lb, pre.ub
            self.stats["presolve_fixed"], self.stats["dead_fixed"] = pre.fixed_by_bounds, pre.dead
        self.lb, self.ub = lb, ub
        if self.solver is None:
            t0 = self.now()
            self.solver = NodeSolver(replace(std, lb=lb, ub=ub), self.cfg.eps, self.engine,
                                     qp_engine=self.cfg.qp_engine, int_tol=self.cfg.int_tol,
                                     ray_cache=self.cfg.ray_cache,
                                     restore_states=self.cfg.restore_states,
                                     eps_width=self.cfg.eps_width,
                                     engine_iterations=self.cfg.engine_iterations,
                                     cutoff_stop=self.cfg.cutoff_stop)
            self.stats["setup_time"] = self.now() - t0
        return ""

    def _tol(self, tree: Tree, gap: float, bound: float) -> float:
        """Primal-dual gap a node solve may leave: a share of the requested gap, relative to
        the objective (abs_gap is the only absolute floor; a floor of 1 had node solves stop at
        an absolute 1e-3 on plans costing 3e-5, and the tree end at a 100 % gap)."""
        ref = tree.objective if np.isfinite(tree.objective) else (bound if np.isfinite(bound) else 1.0)
        return max(self.cfg.abs_gap, self.cfg.refine_share * gap * abs(ref))

    def _cost_floor(self) -> float:
        """The cost's own floor, without the dual bound's rounding margin: weighted squares are
        >= 0, so the cost is >= c0 + min over the box of q.x (exactly c0 when q = 0; on the
        humanoid MIQPs the dual bound had come out at -1e-10 against this 0, a gap just above 1)."""
        std = self.std
        if (std.w < 0).any():
            return -np.inf
        used = std.q != 0
        q, lo, hi = std.q[used], self.lb[used], self.ub[used]
        return float(std.c0 + np.minimum(q * lo, q * hi).sum())

    def _verified(self, x: np.ndarray) -> float | None:
        """heuristics.verified with the settings' absolute ``point_tol``."""
        return verified(self.std, x, abs_tol=self.cfg.point_tol)

    def _box(self, node: Node):
        lb, ub = self.lb.copy(), self.ub.copy()
        lb[self.ints], ub[self.ints] = node.lbI, node.ubI
        return lb, ub

    # -- heuristics -----------------------------------------------------------------------
    def _repair(self, tree: Tree, x, lb, ub, sense) -> bool:
        t0 = self.now()
        # with cutoff_stop, a repair QP whose bound reaches the incumbent's cost stops there
        cut = tree.objective if self.cfg.cutoff_stop is not None else -np.inf
        found = round_and_repair(self.std, self.solver, x, lb, ub, sense, self.cfg.point_tol, cut)
        self.stats["heuristic_time"] += self.now() - t0
        if found is not None and tree.offer(*found):
            self.stats["heuristic_found"] += 1
            return True
        return False

    def _complete(self, tree: Tree, ws: WarmStart) -> None:
        """A partial warm start that gives every integer: those fixed, the continuous rest
        solved by the node QP re-centred to convergence (its proximal term would otherwise pull
        the point towards the zeros it was given), offered as an incumbent if verified; if the
        node QP's point fails the check (not when it certifies infeasibility), by the convex
        solve other back-ends use (``warmstart.completed``). Its cost goes into the stats
        (inf: infeasible)."""
        x = integers_given(self.std, ws)
        if x is None:
            return
        ints = self.std.integer
        lb, ub = self.lb.copy(), self.ub.copy()
        lb[ints] = ub[ints] = np.clip(np.round(x[ints]), self.lb[ints], self.ub[ints])
        sol = self.solver.solve(lb, ub, None, center=x, tol=self.cfg.abs_gap, refine=LEAF_REFINE)
        cost = None
        if sol.status == "optimal":
            y = sol.x.copy()
            y[ints] = lb[ints]
            cost = self._verified(y)
        if cost is None and sol.status != "infeasible":      # (node infeasibility is certified)
            full = completed(self.std, ws)
            if full.complete and full.feasible:
                y, cost = full.x, self._verified(full.x)
        if cost is not None:
            tree.offer(y, cost)
        self.stats["warm_start_cost"] = np.inf if cost is None else cost

    def _complete_modes(self, tree: Tree, values: np.ndarray, active) -> None:
        """An extra start that gives only the integers (``values``, one per integer column):
        those fixed, the continuous rest solved by the node QP from the engine's working set
        (``active``: the last root's, so the engine continues from its own state) re-centred
        to convergence, offered as an incumbent if verified."""
        lb, ub = self.lb.copy(), self.ub.copy()
        v = np.clip(np.round(values), self.lb[self.ints], self.ub[self.ints])
        lb[self.ints] = ub[self.ints] = v
        try:
            lb, ub = self.prop(lb, ub, self.std.integer, rounds=self.cfg.propagate or 1)
        except InfeasibleBounds:
            return
        sol = self.solver.solve(lb, ub, active, tol=self.cfg.abs_gap, refine=MODE_REFINE)
        if sol.status == "optimal":
            y = sol.x.copy()
            y[self.ints] = v
            cost = self._verified(y)
            if cost is None and self.cfg.point_tol < np.inf:
                tight = self.solver.solve_tight(lb, ub, sol.sense, sol.x, self.cfg.abs_gap)
                if tight is not None and tight.status == "optimal":
                    y = tight.x.copy()
                    y[self.ints] = v
                    cost = self._verified(y)
            if cost is not None and tree.offer(y, cost):
                self.stats["mode_starts_found"] += 1

    def _probe_box(self, tree: Tree, gap: float) -> None:
        """Root probing by box bounds, once an incumbent is known: each free binary set to 1,
        the box propagated and bounded by ``NodeSolver.box_bound``; a side that propagation
        proves infeasible or whose bound reaches the cutoff is removed from the run's box
        (the integer fixed to 0; the side's bound goes into the tree's closed minimum)."""
        thr = tree.threshold(gap, self.cfg.abs_gap)
        cols = self.ints[(self.lb[self.ints] == 0) & (self.ub[self.ints] == 1)]
        if not cols.size:
            return
        b = self.solver.probe_ones(self.prop, cols, self.lb, self.ub, self.std.integer,
                                   max(self.cfg.propagate, 1))
        cut = b >= thr
        if cut.any():
            ub = self.ub.copy()
            ub[cols[cut]] = 0.0
            tree.close(float(b[cut].min()))
            self.ub = ub
            self.stats["probe_fixed"] += int(cut.sum())

    def _propagated(self, lb, ub):
        """The box after ``propagate`` rounds of bound propagation; (None, None) when they
        prove it infeasible."""
        if not self.cfg.propagate:
            return lb, ub
        t0 = self.now()
        try:
            lb, ub = self.prop(lb, ub, self.std.integer, rounds=self.cfg.propagate)
        except InfeasibleBounds:
            lb = ub = None
            self.stats["propagate_pruned"] += 1
        self.stats["propagate_time"] += self.now() - t0
        return lb, ub

    # -- one node -------------------------------------------------------------------------
    def _process(self, tree: Tree, node: Node, gap: float):
        """Solve a node; returns (children, index of the child to dive into). When strong
        branching finds one side of a candidate cut off, the node keeps the other side and is
        solved once more before it branches."""
        cfg = self.cfg
        box, branch = self._box(node), node.branch
        for rnd in range(2):
            lb, ub = self._propagated(*box)
            if lb is None:  # activity bounds prove the node infeasible
                self.nodes += rnd == 0
                return [], None
            node.lbI, node.ubI = lb[self.ints], ub[self.ints]
            if cfg.box_bound and rnd == 0 and math.isfinite(tree.threshold(gap, cfg.abs_gap)):
                b = self.solver.box_bound(lb, ub)
                if b >= tree.threshold(gap, cfg.abs_gap):  # pruned by its box, before any QP
                    self.nodes += 1
                    self.stats["box_pruned"] += 1
                    tree.close(max(b, node.bound))
                    return [], None
            sol = self.solver.solve(lb, ub, node.sense, node.center, self._tol(tree, gap, node.bound),
                                    cutoff=tree.threshold(gap, cfg.abs_gap))
            self.nodes += rnd == 0
            if sol.status == "infeasible":
                return [], None
            if sol.status == "unresolved":  # no trusted answer: never prune, split on a free column
                free = np.flatnonzero(node.lbI < node.ubI)
                if not free.size:
                    tree.close(node.bound)
                    self.stats["unresolved_leaves"] += 1
                    return [], None
                return self._split(node, node.bound, int(free[0]), node.lbI[free[0]] + 0.5, None,
                                   center=node.center), 0
            bound = max(sol.bound, node.bound)
            if branch is not None and rnd == 0:
                k, up, parent_bound, frac = branch
                self.pc.update(k, up, bound - parent_bound, frac)
            if bound >= tree.threshold(gap, cfg.abs_gap):
                tree.close(bound)
                return [], None
            xi = sol.x[self.ints]
            dist = np.abs(xi - np.round(xi))
            free = node.lbI < node.ubI
            cand = np.flatnonzero((dist > cfg.int_tol) & free)
            if not cand.size:
                return self._leaf(tree, node, sol, lb, ub, bound, xi, free, gap)
            if (self.nodes == 1 or self.nodes % cfg.heuristic_every == 0) and rnd == 0 and \
                    self.now() < self.solver.deadline:
                if self._repair(tree, sol.x, lb, ub, sol.sense):
                    tree.prune(tree.threshold(gap, cfg.abs_gap))
                    if bound >= tree.threshold(gap, cfg.abs_gap):
                        tree.close(bound)
                        return [], None
            k, child_bounds, reductions, raised = self._select(
                tree, gap, bound, xi, cand, lb, ub, sol.sense, sol.x, node.depth,
                strong_ok=rnd == 0)
            bound = max(bound, raised)
            if bound >= tree.threshold(gap, cfg.abs_gap):
                tree.close(bound)
                return [], None
            if not reductions:
                break
            self.stats["strong_reductions"] += len(reductions)
            for i, keep_up, dropped in reductions:
                tree.close(dropped)  # the side cut off leaves the tree with its bound
                j, v = self.ints[cand[i]], np.floor(xi[cand[i]])
                if keep_up:
                    lb[j] = v + 1
                else:
                    ub[j] = v
            box = (lb, ub)
            node.bound, node.sense, node.center = bound, sol.sense, sol.x
        children = self._split(node, bound, k, xi[k], sol.sense, child_bounds, sol.x)
        pref = children[1 if xi[k] - np.floor(xi[k]) >= 0.5 else 0]
        kept = [c for c in children if c is not None]
        if not kept:
            return [], None
        return kept, next((i for i, c in enumerate(kept) if c is pref), 0)

    def _leaf(self, tree: Tree, node: Node, sol, lb, ub, bound, xi, free, gap):
        """A node whose relaxation is integral: offer its rounded point, close it, or split on
        a free column when its answer is unverified or its bound too loose."""
        cfg = self.cfg
        y = sol.x.copy()
        y[self.ints] = np.round(xi)
        cost = self._verified(y)
        left = np.flatnonzero(free)
        if cost is None and not left.size:
            # every integer fixed, the point off the rows by the engine's tolerance (its primal
            # tolerance is in the scaled space: big-M rows' residuals reach 1e-3): re-solved
            # with a tight one from the same working set before HiGHS is asked
            tight = self.solver.solve_tight(lb, ub, sol.sense, sol.x, self._tol(tree, gap, bound))
            if tight is not None and tight.status == "optimal":
                sol, bound = tight, max(bound, tight.bound)
                y = sol.x.copy()
                y[self.ints] = np.round(sol.x[self.ints])
                cost = self._verified(y)
                self.stats["tight_leaves"] += 1
        # offered first, so the leaf's tolerance is relative to its own cost when that is the
        # new incumbent: a leaf closed with a bound within the old incumbent's tolerance left
        # the tree exhausted unproven (a humanoid one-step tick: 1.3e-6 under 6.6e-4)
        if cost is not None and tree.offer(y, cost):
            tree.prune(tree.threshold(gap, cfg.abs_gap))

        def loose():
            return cost is None or cost - bound > self._tol(tree, gap, bound)
        if not left.size and cost is not None and loose():
            # a loose bound at a leaf is often the multipliers' error on free zero-cost
            # columns times their box width: least-squares multipliers remove it
            lam = self.solver.stationary_multipliers(sol.x, lb, ub)
            bound = max(bound, self.solver.bound(lam, lb, ub))
        if not left.size and cost is not None and bound < tree.threshold(gap, cfg.abs_gap):
            # or the proximal term's pull, which the node solve's few re-centrings left: the
            # leaf's QP re-centred to convergence, where its bound would keep the gap open
            again = self.solver.solve(lb, ub, sol.sense, sol.x, self._tol(tree, gap, bound),
                                      refine=LEAF_REFINE)
            if again.status == "optimal":
                bound = max(bound, again.bound)
        if not left.size and (cost is None or (loose() and bound < tree.threshold(gap, cfg.abs_gap))):
            # a leaf left unverified, or with a bound that would keep the gap open: ask the
            # second method (a bound at the cutoff closes the leaf below, whatever its own
            # cost: later incumbents only lower the cutoff); a verified point proves the leaf
            # feasible, so no Farkas LP is asked for then
            alt = self.solver.second_opinion(lb, ub, feasible=cost is not None)
            if alt.status == "infeasible" and cost is None:
                return [], None
            if alt.status == "optimal":
                bound = max(bound, alt.bound)
                z = alt.x.copy()
                z[self.ints] = np.round(z[self.ints])
                alt_cost = self._verified(z)
                if alt_cost is not None and (cost is None or alt_cost < cost):
                    y, cost = z, alt_cost
                    if tree.offer(y, cost):
                        tree.prune(tree.threshold(gap, cfg.abs_gap))
        if bound >= tree.threshold(gap, cfg.abs_gap):
            tree.close(bound)
            return [], None
        if not left.size:
            tree.close(bound)
            if cost is None:
                self.stats["unresolved_leaves"] += 1
            return [], None
        # integral but unverified, or verified with a bound too loose to close the node
        # (an inexact answer): split on a free column
        return self._split(node, bound, int(left[0]), node.lbI[left[0]] + 0.5, sol.sense,
                           center=sol.x), 0

    def _split(self, node, bound, k, value, sense, child_bounds=(None, None), center=None):
        """Down child (x_k <= floor value) and up child (x_k >= ceil value); None if pruned."""
        out = []
        fl = np.floor(value)
        for up, cb in ((False, child_bounds[0]), (True, child_bounds[1])):
            if cb is not None and cb == np.inf:
                out.append(None)
                continue
            lbI, ubI = node.lbI.copy(), node.ubI.copy()
            if up:
                lbI[k] = fl + 1
            else:
                ubI[k] = fl
            frac = (value - fl) if not up else (fl + 1 - value)
            b = bound if cb is None else max(bound, cb)
            out.append(Node(b, node.depth + 1, lbI, ubI, sense, (k, up, bound, frac), center))
        return out

    def _select(self, tree, gap, bound, xi, cand, lb, ub, sense, center, depth, strong_ok=True):
        """Pseudo-cost product score; strong branching (certified child bounds) on unreliable
        candidates when ``strong_ok`` (the node's first solve). Returns (integer column, (down
        bound, up bound) or Nones, reductions, raised): ``reductions`` lists (position in
        ``cand``, up, the other side's bound) for candidates whose other side reached the
        cutoff, so the node keeps only that side; ``raised`` is the best min(down, up) over them
        (a valid node bound)."""
        f = xi[cand] - np.floor(xi[cand])
        score = self.pc.scores(cand, f)
        best_sb, reductions = {}, []
        strong = self.cfg.strong_candidates if depth <= self.cfg.strong_depth and strong_ok else 0
        if depth == 0 and strong_ok and self.cfg.root_strong_candidates is not None:
            strong = self.cfg.root_strong_candidates
        unrel = self.pc.unreliable(cand) if strong > 0 else None
        if strong > 0 and unrel.any():
            cutoff = tree.threshold(gap, self.cfg.abs_gap)
            order = np.argsort(-score)
            picks = [i for i in order if unrel[i]][:strong]
            for i in picks:
                if self.now() >= self.solver.deadline:
                    break
                k = int(cand[i])
                j = self.ints[k]
                res = []
                for up in (False, True):
                    if up and self.now() >= self.solver.deadline:
                        res.append(bound)  # out of time: the up child keeps the parent's bound
                        continue
                    l2, u2 = lb.copy(), ub.copy()
                    if up:
                        l2[j] = np.floor(xi[k]) + 1
                    else:
                        u2[j] = np.floor(xi[k])
                    s = self.solver.solve(l2, u2, sense, center, self._tol(tree, gap, bound),
                                          cutoff=cutoff)
                    self.stats["strong_solves"] += 1
                    cb = np.inf if s.status == "infeasible" else (
                        max(s.bound, bound) if s.status in ("optimal", "cutoff") else bound)
                    res.append(cb)
                    frac = (xi[k] - np.floor(xi[k])) if not up else (np.floor(xi[k]) + 1 - xi[k])
                    if np.isfinite(cb):
                        self.pc.update(k, up, cb - bound, frac)
                    elif s.status == "infeasible":  # measured: no need to strong-branch it again
                        self.pc.update_infeasible(k, up)
                best_sb[i] = tuple(res)
                d, u = res
                if self.cfg.strong_reductions and (d >= cutoff) != (u >= cutoff):
                    reductions.append((i, d >= cutoff, d if d >= cutoff else u))
            score = self.pc.scores(cand, f)
            for i, (d, u) in best_sb.items():
                gd = min(d - bound, 1e12)
                gu = min(u - bound, 1e12)
                score[i] = max(gd, 1e-6) * max(gu, 1e-6)
        i = int(np.argmax(score))
        raised = max((min(d, u) for d, u in best_sb.values()), default=-np.inf)
        return int(cand[i]), best_sb.get(i, (None, None)), reductions, raised

    # -- the loop -------------------------------------------------------------------------
    def _explore(self, tree: Tree, root: Node, gap, deadline, node_limit, main=True):
        """Search from ``root`` until the gap is proven, the tree is exhausted, or a limit
        stops it; returns why ("gap", "exhausted", "time", "nodes"). On return every node
        still unresolved is in ``tree`` (a node in hand is put back), so ``tree.global_bound()``
        bounds the optimum."""
        current = root
        start = self.nodes

        def stop(why):
            if main:    # the depth of the node in hand (-1: none), for the stats
                self.stats["end_depth"] = -1 if current is None else current.depth
            if current is not None:
                tree.push(current)
            return why
        while True:
            active = current.bound if current is not None else np.inf
            gb = tree.global_bound(active)
            if main:
                tree.record(gb)
            if relative_gap(tree.objective, gb) <= gap or tree.objective - gb <= self.cfg.abs_gap:
                return stop("gap")
            if current is None:
                if not tree.heap:
                    return stop("exhausted")
                current = tree.pop()
            if self.now() >= deadline:
                return stop("time")
            if node_limit is not None and self.nodes - start >= node_limit:
                return stop("nodes")
            if current.bound >= tree.threshold(gap, self.cfg.abs_gap):
                tree.close(current.bound)
                current = None
                continue
            had = tree.objective
            children, dive = self._process(tree, current, gap)
            current = None
            if main and tree.objective < had and self._pending_neighbourhood:
                self._pending_neighbourhood = False
                self._neighbourhood(tree, gap, deadline)
            if not children:
                continue
            child = children[dive]
            for c in children:
                if c is not child:
                    tree.push(c)
            lowest = min(tree.open_min(), child.bound)
            if not np.isfinite(tree.objective) or \
                    child.bound <= lowest + self.cfg.plunge * (tree.objective - lowest):
                current = child
            else:
                tree.push(child)

    def _neighbourhood(self, tree: Tree, gap, deadline):
        """Sub-search with the integers fixed where the root relaxation agrees with the
        incumbent; it only improves the incumbent (its bounds are not global)."""
        if tree.incumbent is None or self._root_x is None or self.cfg.neighbourhood_nodes <= 0:
            return
        inc = tree.incumbent[self.ints]
        fix = neighbourhood(inc, self._root_x[self.ints]) & (self.lb[self.ints] < self.ub[self.ints])
        if fix.all() or not fix.any():
            return
        lbI, ubI = self.lb[self.ints].copy(), self.ub[self.ints].copy()
        lbI[fix] = ubI[fix] = inc[fix]
        sub = Tree(t0=tree.t0, now=self.now, incumbent=tree.incumbent, objective=tree.objective)
        n0 = self.nodes
        self._explore(sub, Node(self._root_bound, 0, lbI, ubI, self._root_sense, None, self._root_x),
                      gap, deadline,
                      self.cfg.neighbourhood_nodes, main=False)
        self.stats["neighbourhood_nodes"] += self.nodes - n0
        if sub.objective < tree.objective:
            tree.offer(sub.incumbent, sub.objective)
            tree.prune(tree.threshold(gap, self.cfg.abs_gap))

    def run(self, time_limit: float | None, gap: float, warm_start: WarmStart | None,
            lb: np.ndarray | None = None, ub: np.ndarray | None = None,
            mode_starts: list | None = None) -> SearchOutcome:
        """Search; ``lb``/``ub`` replace the model's column bounds for this run (a
        :class:`~contactmip.mip.bnb.session.Session` runs one Search per tick); a feasible
        full ``warm_start`` is the first incumbent, an infeasible one's integers are repaired,
        a partial one is completed, all before the root."""
        t0 = self.now()
        deadline = t0 + (time_limit if time_limit is not None else np.inf)
        tree = Tree(t0=t0, now=self.now)
        lb = self.std.lb if lb is None else lb
        ub = self.std.ub if ub is None else ub
        if lb is not self.std.lb or ub is not self.std.ub:
            self.std = replace(self.std, lb=lb, ub=ub)
        self._reset_run()
        msg = self._setup(self.std.lb, self.std.ub)
        if msg:
            self.stats["end"] = "presolve"
            return SearchOutcome("infeasible", None, np.inf, np.inf, 0, [], f"bnb presolve: {msg}",
                           self._stats(t0))
        self.solver.deadline, self.solver.now = deadline, self.now
        if warm_start is not None and warm_start.complete:
            x = warm_start.x
            cost = self._verified(x) if warm_start.feasible else None
            if cost is not None:
                tree.offer(x, cost)
            else:
                self._repair(tree, x, self.lb, self.ub, None)
        elif warm_start is not None:
            self._complete(tree, warm_start)
        for values in mode_starts or ():  # integer assignments (e.g. the previous tick's modes)
            self._complete_modes(tree, values, self._root_sense)
        if self.cfg.probe_box and math.isfinite(tree.threshold(gap, self.cfg.abs_gap)):
            self._probe_box(tree, gap)
        root = Node(-np.inf, 0, self.lb[self.ints].copy(), self.ub[self.ints].copy())
        lb, ub = self._box(root)
        # with root_cutoff the root is solved as any node: a fractional root below the cutoff is
        # not re-centred, and one past it may stop there (cutoff_stop)
        cut = tree.threshold(gap, self.cfg.abs_gap) if self.cfg.root_cutoff else -np.inf
        # a re-run (a Session's next tick) starts from the last root's active set
        sol = self.solver.solve(lb, ub, self._root_sense, None,
                                self._tol(tree, gap, -np.inf), cutoff=cut)
        if sol.status == "infeasible":
            self.nodes = 1
            self.stats["end"] = "root"
            return SearchOutcome("infeasible", None, np.inf, np.inf, 1, [(self.now() - t0, np.inf, np.inf)],
                           f"bnb: root relaxation infeasible ({sol.method} certificate)", self._stats(t0))
        self._root_x = sol.x if sol.status == "optimal" else None
        if sol.status != "cutoff":  # (a solve stopped at the cutoff has no working set)
            self._root_sense = sol.sense
        bound = sol.bound if sol.status == "cutoff" else -np.inf
        if sol.status == "optimal":
            bound = sol.bound
            root.sense, root.center = sol.sense, sol.x  # its first visit continues from here
            if self.solver._integral(sol.x):  # an integral root is the first incumbent
                y = sol.x.copy()
                y[self.ints] = np.round(y[self.ints])
                cost = self._verified(y)
                if cost is not None:
                    tree.offer(y, cost)
        if bound < tree.threshold(gap, self.cfg.abs_gap):  # the root does not close the gap
            # the dual function at zero multipliers (the cost's minimum over the box): a floor
            # under the root's bound, which inexact multipliers can leave far below it
            bound = max(bound, self.solver.bound(np.zeros(self.std.n + self.std.m), self.lb, self.ub),
                        self._cost_floor())
        if self.cfg.root_clarabel and bound < tree.threshold(gap, self.cfg.abs_gap):
            # and the dual function at an interior point's multipliers: the relaxation's value,
            # where the engine's proximal solves had stopped far below it (humanoid: 0 against
            # Clarabel's 0.0133 on a sample with incumbent 0.0251)
            bound = max(bound, self.solver.clarabel_bound(lb, ub, deadline))
        self._root_bound = root.bound = bound
        self._pending_neighbourhood = True
        if tree.incumbent is not None:
            self._pending_neighbourhood = False
            self._neighbourhood(tree, gap, deadline)
        why = self._explore(tree, root, gap, deadline, self.cfg.node_limit)
        bound = tree.global_bound()
        tree.record(bound)
        self.stats["end"], self.stats["open_nodes"] = why, len(tree)
        stats = self._stats(t0)
        if tree.incumbent is None:
            if why == "exhausted" and bound == np.inf:
                return SearchOutcome("infeasible", None, np.inf, np.inf, self.nodes, tree.trace,
                               "bnb: every node certified infeasible or pruned", stats)
            status = "error" if why == "exhausted" else "time_limit"
            return SearchOutcome(status, None, np.inf, bound, self.nodes, tree.trace,
                           f"bnb: no incumbent ({why}; {self.stats['unresolved_leaves']} unresolved leaves)", stats)
        g = relative_gap(tree.objective, bound)
        if why in ("gap", "exhausted") and (g <= gap or tree.objective - bound <= self.cfg.abs_gap):
            status, msg = "optimal", f"bnb: gap {g:.2e} proven"
        elif why == "exhausted":
            status, msg = "error", (f"bnb: tree exhausted at gap {g:.2e} with "
                                    f"{self.stats['unresolved_leaves']} unresolved leaves")
        else:
            status, msg = "time_limit", f"bnb: stopped by {why} limit at gap {g:.2e}"
        return SearchOutcome(status, tree.incumbent, tree.objective, bound, self.nodes, tree.trace, msg, stats)

    def _stats(self, t0) -> dict:
        total = self.now() - t0
        s = dict(self.stats)
        if self.solver is not None:
            s.update(self.solver.stats)
        qp = sum(s.get(k, 0.0) for k in ("qp_time", "farkas_time", "highs_qp_time",
                                              "clarabel_qp_time"))
        s.update(total_time=total, node_qp_time=qp, bookkeeping_time=max(total - qp, 0.0),
                 nodes_per_s=self.nodes / total if total > 0 else 0.0)
        return s
