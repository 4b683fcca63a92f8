"""The certified node bound and the infeasibility certificate, checked against Clarabel; a node
solver that lies must not produce a wrong bound or a wrong answer."""
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from bench.bnb.instances import random_miqp
from contactmip.mip import BackendUnavailable, Model, solve
from contactmip.mip.bnb import NodeSolver, QPAnswer, Search, Settings
from contactmip.mip.bnb.dualqp import SparseDualEngine, _unit_rows
from contactmip.mip.bnb.engine import DaqpEngine
from contactmip.mip.convex import solve_relaxation
from tests.test_bnb_bruteforce import enumerate_optimum, tol


def feasible_relaxations(rng, count=20):
    """(model, Clarabel's optimum of its relaxation, node solver) for random tiny MIQPs whose
    relaxation is feasible."""
    for _ in range(count):
        m, _, _ = random_miqp(rng, nx=4, nz=5)
        std = m.compile()
        ref = solve_relaxation(std)
        if ref.status == "optimal":
            yield std, ref, NodeSolver(std)


def test_dual_bound_is_valid_for_any_multipliers_and_tight_for_good_ones():
    rng = np.random.default_rng(3)
    for std, ref, ns in feasible_relaxations(rng):
        for _ in range(20):  # arbitrary multipliers of any sign and size
            lam = rng.normal(scale=10 ** rng.uniform(-3, 2), size=std.n + std.m)
            assert ns.bound(lam, std.lb, std.ub) <= ref.objective + 1e-7
        sol = ns.solve(std.lb, std.ub, None, tol=1e-9, refine=6)
        assert sol.status == "optimal"
        assert sol.bound <= ref.objective + 1e-7
        assert sol.bound >= ref.objective - 1e-4 * max(1, abs(ref.objective))


def test_farkas_certificate_of_an_infeasible_box():
    m = Model()
    x = m.add_vars(3, lb=0, ub=1)
    z = m.add_vars(1, kind="binary")
    m.add(x.sum() + z.sum() >= 2.5)
    m.add_cost_squares(x)
    std = m.compile()
    ns = NodeSolver(std)
    lb, ub = std.lb.copy(), std.ub.copy()
    ub[:3] = 0.4  # x.sum() + z <= 2.2 < 2.5
    ray = ns.check.farkas(lb, ub)
    assert ns.farkas_bound(ray, lb, ub) == np.inf
    assert ns.farkas_bound(np.zeros(std.m), lb, ub) == -np.inf  # a ray that proves nothing
    assert ns.solve(lb, ub, None).status == "infeasible"
    ub[:3] = 0.6  # feasible: no certificate
    assert ns.check.farkas(lb, ub) is None
    assert ns.solve(lb, ub, None).status == "optimal"


def test_unsupported_models_raise_backend_unavailable():
    m = Model()
    x = m.add_vars(2, lb=-1, ub=1)
    m.add_vars(1, kind="binary")
    m.add_cost_squares(x.sum())  # P singular on the columns it touches
    with pytest.raises(BackendUnavailable, match="singular|positive definite"):
        solve(m, "bnb")
    m = Model()
    x = m.add_vars(2, lb=-1, ub=1)
    y = m.add_vars(1)  # zero cost, unbounded, not bounded by any row
    m.add_vars(1, kind="binary")
    m.add(y - x[0] >= -5.0)
    m.add_cost_squares(x)
    with pytest.raises(BackendUnavailable, match="infinite bound"):
        solve(m, "bnb")
    m = Model()
    x = m.add_vars(2, lb=-1, ub=1)
    m.add_soc(1.0, x)
    m.add_cost_squares(x)
    with pytest.raises(BackendUnavailable, match="cones"):
        solve(m, "bnb")


class LyingEngine:
    """The node solver's engine, but it lies: false infeasibility claims (with garbage Farkas
    rays or none), garbage multipliers, perturbed points."""

    def __init__(self, inner, rng):
        self.inner, self.rng = inner, rng
        self.lies = 0

    def solve(self, f, bl, bu, sense):
        ans = self.inner.solve(f, bl, bu, sense)
        u = self.rng.uniform()
        if u < 0.25:
            self.lies += 1
            ray = self.rng.normal(size=bl.size - f.size) if u < 0.125 else None
            return QPAnswer(-1, None, None, 0, ray=ray)
        if u < 0.5 and ans.lam is not None:
            self.lies += 1
            lam = ans.lam * self.rng.uniform(-3, 3, ans.lam.size) + self.rng.normal(size=ans.lam.size)
            return QPAnswer(1, ans.x, lam, ans.iterations)
        if u < 0.65 and ans.x is not None:
            self.lies += 1
            return QPAnswer(1, ans.x + self.rng.normal(scale=0.3, size=ans.x.size), ans.lam, 0)
        if u < 0.7:
            self.lies += 1
            return QPAnswer(3, ans.x, ans.lam, 0)  # an unknown failure flag
        return ans


def enumerated(rng, count: int, nz: int):
    """(i, model, enumerated optimum) of ``count`` random tiny MIQPs, every other one with
    zero-cost columns."""
    for i in range(count):
        m, _, _ = random_miqp(rng, nx=3, nz=nz, with_zero_cost=bool(i % 2))
        std = m.compile()
        yield i, std, enumerate_optimum(std)


def honest_engine(std, qp_engine: str):
    """The node QP engine a search of ``std`` builds, to be wrapped by a test's engine."""
    search = Search(std, Settings(qp_engine=qp_engine))
    search._setup(std.lb, std.ub)
    return search.solver.engine


@pytest.mark.parametrize("qp_engine", ["sparse", "daqp"])
def test_a_lying_node_solver_never_gives_a_wrong_bound(qp_engine):
    rng = np.random.default_rng(11)
    lies = 0
    for i, std, opt in enumerated(rng, 25, nz=5):
        engine = LyingEngine(honest_engine(std, qp_engine), np.random.default_rng(i))
        out = Search(std, Settings(), engine=engine).run(None, 1e-7, None)
        lies += engine.lies
        if not np.isfinite(opt):
            assert out.status == "infeasible"
            continue
        assert out.bound <= opt + tol(opt)
        assert out.x is not None and abs(out.objective - opt) <= tol(opt)
        assert max(std.residuals(out.x).values()) <= 1e-5
    assert lies > 50


class WildMultipliers:
    """The engine's points with multipliers far from its own: a valid but very loose bound."""

    def __init__(self, inner, rng):
        self.inner, self.rng = inner, rng

    def solve(self, f, bl, bu, sense):
        ans = self.inner.solve(f, bl, bu, sense)
        if ans.lam is None:
            return ans
        return QPAnswer(ans.flag, ans.x, 1e3 * self.rng.normal(size=ans.lam.size), ans.iterations)


def test_the_root_bound_is_never_below_the_zero_multiplier_floor():
    """Inexact multipliers can put the dual bound far below zero; the root keeps the floor
    (the dual function at zero multipliers) under it, as the humanoid benchmark needs."""
    rng = np.random.default_rng(5)
    for i in range(10):
        m, _, _ = random_miqp(rng, nx=3, nz=5)
        std = m.compile()
        honest = Search(std, Settings())
        honest._setup(std.lb, std.ub)
        search = Search(std, Settings(node_limit=0),
                        engine=WildMultipliers(honest.solver.engine, np.random.default_rng(i)))
        out = search.run(None, 1e-7, None)
        if out.status == "infeasible":
            continue
        floor = search.solver.bound(np.zeros(std.n + std.m), search.lb, search.ub)
        assert out.bound >= floor - 1e-9 * (1 + abs(floor))
        opt = enumerate_optimum(std)
        assert out.bound <= opt + tol(opt)


def test_the_root_takes_clarabels_bound_where_the_engines_multipliers_are_poor():
    """``root_clarabel``: with an engine whose multipliers are far off (a valid, loose bound),
    the root's bound is still the relaxation's optimum (Clarabel's multipliers through the
    dual function), and never above the enumerated optimum; without it, the loose bound."""
    rng = np.random.default_rng(8)
    lifted = 0
    for i, std, opt in enumerated(rng, 12, nz=5):
        rel = solve_relaxation(std)
        if rel.status != "optimal":
            continue
        bounds = {}
        for on in (False, True):
            engine = WildMultipliers(honest_engine(std, "sparse"), np.random.default_rng(i))
            out = Search(std, Settings(node_limit=0, root_clarabel=on), engine=engine).run(
                None, 1e-7, None)
            bounds[on] = out.bound
            assert out.bound <= opt + tol(opt)
        assert bounds[True] >= rel.objective - 1e-6 * max(1.0, abs(rel.objective))
        lifted += bounds[True] > bounds[False] + 1e-3 * max(1.0, abs(rel.objective))
    assert lifted >= 3


def test_the_root_bound_keeps_the_cost_floor_without_rounding_margin():
    """A relaxation whose optimum is the cost's floor (0 here, the humanoid MIQPs' case): the
    dual bound alone comes out a rounding margin below it, which read as a gap just above 1;
    the root takes the floor itself. Stopped after the root, the bound is exactly 0."""
    m = Model()
    x = m.add_vars(3, lb=-2.0, ub=2.0, name="x")
    z = m.add_vars(1, kind="binary", name="z")
    m.implies(z, x[0:1] >= 1.0)  # z = 1: x0 >= 1; z = 0: x0 <= -1
    m.implies(z, x[0:1] <= -1.0, when=0)
    m.add_cost_squares(x)
    std = m.compile()
    out = Search(std, Settings(node_limit=0)).run(None, 1e-7, None)
    assert out.bound == 0.0 and out.objective > 0.5  # the root's rounding found x0 = +-1
    assert out.bound <= enumerate_optimum(std)


@pytest.mark.parametrize("qp_engine", ["sparse", "daqp"])
def test_children_warm_started_from_the_engine_state_match_cold_solves(qp_engine):
    """Each child is solved from whatever working set the engine holds (a sibling's, or an
    infeasible child's); its bound and point must agree with a fresh solver's cold solve."""
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(15):
        m, _, _ = random_miqp(rng, nx=4, nz=5)
        std = m.compile()
        warm, ints = NodeSolver(std, qp_engine=qp_engine), np.flatnonzero(std.integer)
        root = warm.solve(std.lb, std.ub, None, tol=1e-9, refine=6)
        if root.status != "optimal":
            continue
        for k in ints:
            for v in (0.0, 1.0):
                lb, ub = std.lb.copy(), std.ub.copy()
                lb[k] = ub[k] = v
                w = warm.solve(lb, ub, root.sense, tol=1e-9, refine=6)
                c = NodeSolver(std, qp_engine=qp_engine).solve(lb, ub, None, tol=1e-9, refine=6)
                ref = solve_relaxation(replace(std, lb=lb, ub=ub))
                if w.status == "infeasible":  # a certified claim must be true
                    assert ref.status != "optimal"
                if ref.status != "optimal":
                    continue
                assert w.status == "optimal" and w.bound <= ref.objective + 1e-7
                assert abs(w.bound - c.bound) <= 1e-4 * max(1.0, abs(ref.objective))
                checked += 1
    assert checked > 50


def test_stationary_multipliers_close_the_bound_that_noisy_ones_leave_open():
    """Multipliers off by 1e-3 on a QP with wide zero-cost boxes lose |r_j| x width in the dual
    bound; least-squares multipliers at the active-set solution recover it, and the bound stays
    valid (Clarabel's optimum as the reference)."""
    rng = np.random.default_rng(11)
    checked, opened = 0, 0
    for std, ref, ns in feasible_relaxations(rng):
        sol = ns.solve(std.lb, std.ub, None, tol=1e-10, refine=6)
        exact = ns.bound(ns.stationary_multipliers(sol.x, std.lb, std.ub), std.lb, std.ub)
        assert exact <= ref.objective + 1e-7
        assert exact >= ref.objective - 1e-6 * max(1, abs(ref.objective))
        noisy = ns.bound(sol.sense.lam + rng.normal(scale=1e-3, size=std.n + std.m), std.lb, std.ub)
        opened += noisy < ref.objective - 1e-4 * max(1, abs(ref.objective))
        checked += 1
    assert checked >= 10 and opened >= checked // 2


def test_dependent_equalities_with_every_binary_fixed_are_solved():
    """'Exactly one' over binaries that are all fixed makes DAQP's equalities dependent
    (it refuses them with flag -6): the node is re-solved with the fixed boxes opened, and the
    search matches enumeration."""
    m = Model()
    x = m.add_vars(2, lb=-5.0, ub=5.0, name="x")
    z = m.add_vars(3, kind="binary", name="z")
    m.exactly_one(z)
    targets = np.array([[1.0, 2.0], [-2.0, 0.5], [3.0, -1.0]])
    for k in range(3):  # z_k => x within 0.5 of target k
        m.implies(z[k], x <= targets[k] + 0.5, name=f"up{k}")
        m.implies(z[k], x >= targets[k] - 0.5, name=f"lo{k}")
    m.add(x[0] + x[1] == 1.5, "line")
    m.add_cost_squares(x - np.array([0.2, 0.1]))
    std = m.compile()
    ns = NodeSolver(std)
    for k in range(3):
        lb, ub = std.lb.copy(), std.ub.copy()
        zi = np.flatnonzero(std.integer)
        lb[zi] = ub[zi] = np.eye(3)[k]
        sol = ns.solve(lb, ub, None)
        assert sol.status in ("optimal", "infeasible")
    res = solve(std, "bnb", gap=1e-6)
    best = enumerate_optimum(std)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(best, rel=1e-6, abs=1e-8)
    assert res.bound <= best + tol(best)


def engine_inputs(std):
    """A node solver of ``std`` and the root QP as the engines take it (regularised Hessian,
    bounds of columns then rows, senses)."""
    ns = NodeSolver(std, qp_engine="daqp")
    H = std.qp()[0].toarray()
    H[ns.Z, ns.Z] += ns.eps
    bl, bu = np.concatenate([std.lb, ns.lo]), np.concatenate([std.ub, ns.hi])
    return ns, H, bl, bu, ns._sense(None, std.lb == std.ub)


@pytest.mark.parametrize("seed", range(3))
def test_sparse_engine_agrees_with_daqp_on_random_qps(seed):
    """Same regularised QP, two engines: the same status, point and certified bound, cold and
    warm-started from the engine's own working set after a bound change."""
    rng = np.random.default_rng(40 + seed)
    compared = 0
    for _ in range(20):
        m, _, _ = random_miqp(rng, nx=4, nz=6)
        std = m.compile()
        ns, H, bl, bu, sense = engine_inputs(std)
        ours = SparseDualEngine(H, ns.p, ns.A, bl, bu, sense)
        theirs = DaqpEngine(H, ns.p, ns.A, bl, bu, sense)
        boxes = [(bl, bu)]
        for k in np.flatnonzero(std.integer)[:3]:
            lo, hi = bl.copy(), bu.copy()
            lo[k] = hi[k] = rng.integers(0, 2)
            boxes.append((lo, hi))
        for i, (lo, hi) in enumerate(boxes):
            a = ours.solve(ns.p, lo, hi, sense if i == 0 else None)
            b = theirs.solve(ns.p, lo, hi, sense if i == 0 else None)
            if b.flag == 1 and a.flag == 1:
                assert np.abs(a.x - b.x).max() <= 1e-6 * (1 + np.abs(b.x).max())
                la = ns.bound(a.lam, lo[:std.n], hi[:std.n])
                lb_ = ns.bound(b.lam, lo[:std.n], hi[:std.n])
                assert la == pytest.approx(lb_, rel=1e-6, abs=1e-8)
                compared += 1
            elif a.flag == -1:  # our claim comes with a ray that proves it
                assert ns.farkas_bound(a.ray, lo[:std.n], hi[:std.n]) == np.inf
    assert compared >= 40


def test_unit_rows_equal_the_scaled_sparse_product():
    """The engine's M = [I; A] R^-1 with unit rows, by its own kernel, equals scipy's product
    scaled row by row (zero rows of A keep norm 1 and no entries)."""
    rng = np.random.default_rng(7)
    for trial in range(12):
        n, m = int(rng.integers(1, 40)), int(rng.integers(0, 60))
        B = rng.normal(size=(n, n)) * (rng.random((n, n)) < 0.2)
        R = sla.cholesky(B @ B.T + np.eye(n), lower=False)
        Rinv = sp.csr_array(sla.solve_triangular(R, np.eye(n), lower=False))
        A = sp.csr_array(rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.2))
        ref = sp.csr_array(sp.vstack([sp.identity(n), A]) @ Rinv)
        norms = np.sqrt((ref.multiply(ref)).sum(axis=1)).ravel()
        norms = np.where(norms > 0, norms, 1.0)
        ref = sp.csr_array(sp.diags_array(1 / norms) @ ref)
        Mp, Mi, Mx, norm = _unit_rows(A.indptr.astype(np.int64), A.indices.astype(np.int64),
                                      A.data, Rinv.indptr.astype(np.int64),
                                      Rinv.indices.astype(np.int64), Rinv.data, n)
        M = sp.csr_array((Mx, Mi, Mp), shape=ref.shape)
        assert abs(M - ref).max() <= 1e-12 if ref.nnz else M.nnz == 0
        assert np.allclose(norm, norms)
        for r in range(M.shape[0]):          # each row's columns sorted, no stored zeros
            cols = Mi[Mp[r]:Mp[r + 1]]
            assert (np.diff(cols) > 0).all() and (Mx[Mp[r]:Mp[r + 1]] != 0).all()


def test_sparse_engine_rays_certify_infeasible_nodes():
    """Nodes the sparse engine calls infeasible are closed by its own checked ray (no HiGHS),
    and each is infeasible by an independent LP."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(9)
    certified = 0
    for _ in range(40):
        m, _, _ = random_miqp(rng, nx=3, nz=6)
        std = m.compile()
        ns = NodeSolver(std, qp_engine="sparse")
        ints = np.flatnonzero(std.integer)
        lb, ub = std.lb.copy(), std.ub.copy()
        lb[ints] = ub[ints] = rng.integers(0, 2, ints.size)
        sol = ns.solve(lb, ub, None)
        if sol.method != "engine-ray":
            continue
        certified += 1
        A = std.A.toarray()
        up, down = np.isfinite(std.hi), np.isfinite(std.lo)
        lp = linprog(np.zeros(std.n), A_ub=np.vstack([A[up], -A[down]]),
                     b_ub=np.concatenate([std.hi[up], -std.lo[down]]), bounds=list(zip(lb, ub)))
        assert lp.status == 2  # infeasible
    assert certified >= 5


@pytest.mark.parametrize("qp_engine", ["sparse", "daqp"])
def test_new_rows_in_fixed_columns_shift_the_sides_others_reload_the_engine(qp_engine):
    """A tick's set_rows: new coefficients only in columns fixed by lb == ub keep the engine's
    rows with shifted sides; a new coefficient in a free column reloads them. Either way the
    node's answer must match a fresh solver built on the new rows (Clarabel as the reference)."""
    from contactmip.mip.bnb.kernels import fixed_column_shift

    rng = np.random.default_rng(21)
    checked = {"shifted": 0, "reloaded": 0}
    for _ in range(12):
        m, _, _ = random_miqp(rng, nx=4, nz=5)
        std = m.compile()
        ns = NodeSolver(std, qp_engine=qp_engine)
        if ns.solve(std.lb, std.ub, None, tol=1e-9, refine=6).status != "optimal":
            continue
        lb, ub = std.lb.copy(), std.ub.copy()
        lb[0] = ub[0] = rng.uniform(-1, 1)  # x0 fixed, as a tick's state columns are
        for free_change in (False, True):
            A = std.A.copy()
            in_col = A.indices == (1 if free_change else 0)
            if not in_col.any():
                continue
            A.data[in_col] *= rng.uniform(0.5, 1.5, in_col.sum())
            new = replace(std, A=A, lb=lb, ub=ub)
            assert ns.set_rows(A, std.lo, std.hi, lb, ub)
            shift = np.empty(std.m)
            moved = fixed_column_shift(A.indptr, A.indices, A.data, *ns._A_engine, lb, ub, shift,
                                       np.empty((3, A.nnz)))
            # shifted: the engine kept the old rows; reloaded: it holds the new ones
            assert (moved == 0) if free_change else (moved > 0)
            checked["reloaded" if free_change else "shifted"] += 1
            got = ns.solve(lb, ub, None, tol=1e-9, refine=6)
            ref = solve_relaxation(new)
            if ref.status != "optimal":
                assert got.status != "optimal" or got.bound <= ref.objective
                continue
            fresh = NodeSolver(new, qp_engine=qp_engine).solve(lb, ub, None, tol=1e-9, refine=6)
            assert got.status == fresh.status == "optimal"
            assert got.bound <= ref.objective + 1e-7
            assert abs(got.bound - fresh.bound) <= 1e-4 * max(1.0, abs(ref.objective))
            Ax = A @ got.x  # feasible for the new rows, not the engine's old ones
            assert (np.abs(Ax - np.clip(Ax, std.lo, std.hi)) <= 1e-5 * (1 + np.abs(Ax))).all()
    assert checked["shifted"] >= 5 and checked["reloaded"] >= 5


def test_fixed_column_shift_refuses_free_columns_and_new_patterns():
    import scipy.sparse as sp

    from contactmip.mip.bnb.kernels import fixed_column_shift

    A0 = sp.csr_array(np.array([[1.0, 2.0, 0.0], [0.0, 3.0, 4.0]]))
    lb, ub = np.array([0.5, -1.0, 2.0]), np.array([0.5, 1.0, 2.0])  # columns 0 and 2 fixed
    shift, moved = np.empty(2), np.empty((3, A0.nnz))
    A = A0.copy()
    A.data[[0, 3]] += [1.0, -2.0]  # (0,0) and (1,2): both in fixed columns
    assert fixed_column_shift(A.indptr, A.indices, A.data, A0.indptr, A0.indices, A0.data,
                              lb, ub, shift, moved) == 2
    assert np.allclose(shift, [1.0 * 0.5, -2.0 * 2.0])
    assert np.allclose(moved[:, :2], [[0, 1], [0, 2], [-1.0, 2.0]])  # (row, column, A0 - A)
    x = np.array([0.5, 0.3, 2.0])  # any point of the box
    assert np.allclose(A @ x - shift, A0 @ x)
    A.data[1] += 1.0  # (0,1): column 1 is free
    assert fixed_column_shift(A.indptr, A.indices, A.data, A0.indptr, A0.indices, A0.data,
                              lb, ub, shift, moved) == -1
    B = sp.csr_array(np.array([[1.0, 0.0, 5.0], [0.0, 3.0, 4.0]]))  # another pattern
    assert fixed_column_shift(B.indptr, B.indices, B.data, A0.indptr, A0.indices, A0.data,
                              lb, ub, shift, moved) == -1


@pytest.mark.parametrize("seed", range(2))
def test_sparse_engine_restored_snapshot_solves_as_a_cold_start(seed):
    """A snapshot of the working set (factor and multipliers) after one box, restored after
    solves of other boxes, continues to the same point as a cold solve of the next box; a
    snapshot taken before ``set_rows`` is refused. The search with restored states, the ray
    cache, width-scaled proximal weights and an absolute incumbent tolerance finds the
    enumerated optimum of random MIQPs."""
    rng = np.random.default_rng(60 + seed)
    compared = 0
    for _ in range(15):
        m, _, _ = random_miqp(rng, nx=4, nz=6)
        std = m.compile()
        ns, H, bl, bu, sense = engine_inputs(std)
        eng = SparseDualEngine(H, ns.p, ns.A, bl, bu, sense)
        if eng.solve(ns.p, bl, bu, sense).flag != 1:
            continue
        snap = eng.snapshot()
        ints = np.flatnonzero(std.integer)
        for k in ints[:2]:   # move the engine elsewhere
            lo, hi = bl.copy(), bu.copy()
            lo[k] = hi[k] = 1.0
            eng.solve(ns.p, lo, hi, None)
        lo, hi = bl.copy(), bu.copy()
        lo[ints[-1]] = hi[ints[-1]] = 0.0
        assert eng.restore(snap)
        a = eng.solve(ns.p, lo, hi, None)
        b = SparseDualEngine(H, ns.p, ns.A, bl, bu, sense).solve(ns.p, lo, hi, sense)
        assert a.flag == b.flag
        if a.flag == 1:
            assert np.abs(a.x - b.x).max() <= 1e-6 * (1 + np.abs(b.x).max())
            compared += 1
        eng.set_rows(ns.A)
        assert not eng.restore(snap)
        res = solve(std, "bnb", gap=1e-6, settings={"qp_engine": "sparse", "restore_states": True,
                                                     "ray_cache": 4, "eps_width": 0.5,
                                                     "point_tol": 1e-7})
        best = enumerate_optimum(std)
        if np.isfinite(best):
            assert res.status == "optimal"
            assert res.objective == pytest.approx(best, rel=1e-6, abs=1e-8)
            assert res.bound <= best + tol(best)
        else:
            assert res.status == "infeasible"
    assert compared >= 8


def test_session_mode_starts_are_completed_and_never_change_the_optimum():
    """``Session.solve(mode_starts=...)``: an optimal integer assignment, completed by the node
    QP, is the incumbent after one node; an arbitrary (maybe infeasible) one is harmless; the
    proven optimum is the enumerated one either way."""
    from contactmip.mip.bnb import Session

    rng = np.random.default_rng(81)
    found = 0
    for _ in range(12):
        m, _, _ = random_miqp(rng, nx=4, nz=6)
        std = m.compile()
        best = enumerate_optimum(std)
        if not np.isfinite(best):
            continue
        ref = solve(std, "bnb", gap=1e-6)
        ints = np.flatnonzero(std.integer)
        wild = rng.integers(0, 2, ints.size).astype(float)
        s = Session(std, {"propagate": 3, "node_limit": 1})
        r1 = s.solve(gap=1e-6, mode_starts=[wild, ref.x[ints]])
        assert r1.x is not None and r1.objective <= best + tol(best)
        found += s.search.stats["mode_starts_found"] >= 1
        r = Session(std, {"propagate": 3}).solve(gap=1e-6, mode_starts=[wild])
        assert r.status == "optimal"
        assert r.objective == pytest.approx(best, rel=1e-6, abs=1e-8)
        assert r.bound <= best + tol(best)
    assert found >= 5


def test_box_bound_never_exceeds_the_relaxation_and_prunes_without_changing_the_optimum():
    """``NodeSolver.box_bound``: for random boxes (some pinning costed columns far from the
    cost's centre) it stays below Clarabel's relaxation optimum over the box and, on many,
    above the dual function at zero multipliers (the box moved the cost's minimum); the
    search with ``box_bound``, and with the root probe by box bounds (``probe_box``), finds
    the enumerated optimum."""
    rng = np.random.default_rng(91)
    from contactmip.mip.bnb import Session

    raised = checked = probed = 0
    for std, ref, ns in feasible_relaxations(rng, count=25):
        for _ in range(6):
            lb, ub = std.lb.copy(), std.ub.copy()
            j = rng.choice(ns.Q)
            v = rng.uniform(max(lb[j], -10), min(ub[j], 10))
            lb[j] = ub[j] = v
            rel = solve_relaxation(std, lb=lb, ub=ub)
            b = ns.box_bound(lb, ub)
            if rel.status == "optimal":
                assert b <= rel.objective + 1e-7 * (1 + abs(rel.objective))
                checked += 1
                raised += b > ns.bound(np.zeros(std.n + std.m), lb, ub) + 1e-9
        best = enumerate_optimum(std)
        ints = np.flatnonzero(std.integer)
        for settings in ({"box_bound": True, "propagate": 3},
                         {"box_bound": True, "probe_box": True, "propagate": 3}):
            # the probe runs once an incumbent is known: a completed assignment gives one
            s = Session(std, settings)
            res = s.solve(gap=1e-6, mode_starts=[rng.integers(0, 2, ints.size).astype(float)])
            if np.isfinite(best):
                assert res.status == "optimal"
                assert res.objective == pytest.approx(best, rel=1e-6, abs=1e-8)
                assert res.bound <= best + tol(best)
            probed += s.search.stats["probe_fixed"]
    assert checked >= 60 and raised >= 20 and probed >= 1


def test_clarabel_multipliers_bound_every_node_box_at_its_optimum():
    """The second method's answer (``ClarabelQP``, used where the engine fails) gives,
    through the dual function, a bound no higher than the node's optimum by another code path
    (``convex.solve_relaxation``) and HiGHS's QP solver, and within 1e-6 of it, on random boxes with binaries fixed both ways. The random rows get lower sides and an
    equality through the relaxation's optimum, so every block of its cones is exercised."""
    from contactmip.mip.bnb.nodeqp import ClarabelQP

    rng = np.random.default_rng(5)
    checked = 0
    for std, ref0, _ in feasible_relaxations(rng, 30):
        r = std.A @ ref0.x
        lo = np.where(np.arange(std.m) % 2 == 0, r - rng.uniform(0.0, 0.5, std.m), -np.inf)
        hi = std.hi.copy()
        lo[0] = hi[0] = r[0]
        std = replace(std, lo=lo, hi=hi)
        ns = NodeSolver(std)
        P, p, _ = std.qp()
        cq = ClarabelQP(P, p, ns._A_sparse, ns.lo, ns.hi)
        ints = np.flatnonzero(std.integer)
        for _ in range(3):
            lb, ub = std.lb.copy(), std.ub.copy()
            k = rng.choice(ints, size=2, replace=False)
            lb[k] = ub[k] = rng.integers(0, 2, size=2)
            ref = solve_relaxation(std, lb=lb, ub=ub)
            if ref.status != "optimal":
                continue
            highs = ns.check.solve_qp(lb, ub)
            ans = cq.solve_qp(lb, ub)
            assert ans.flag == 1
            b = ns.bound(ans.lam, lb, ub)
            assert b <= ref.objective + 1e-7 * max(1.0, abs(ref.objective))
            assert b >= ref.objective - 1e-6 * max(1.0, abs(ref.objective))
            if highs.flag == 1:
                assert b <= std.objective(np.clip(highs.x, lb, ub)) + 1e-6
            checked += 1
    assert checked >= 40


class FailingEngine:
    """The node solver's engine, failing every solve: each node goes to the second methods."""

    def __init__(self, inner):
        self.inner = inner

    def solve(self, f, bl, bu, sense):
        return QPAnswer(0, None, None, 0)


@pytest.mark.parametrize("method", ["clarabel", "highs"])
def test_each_second_method_alone_solves_what_the_engine_cannot(method, monkeypatch):
    """With the engine failing every node, the search on HiGHS's Farkas LP and one QP method
    (Clarabel or HiGHS) still ends at the enumerated optimum, or proves infeasibility."""
    from contactmip.mip.bnb import nodeqp

    monkeypatch.setattr(nodeqp, "QP_METHODS", (method,))
    rng = np.random.default_rng(23)
    used = 0
    for _, std, opt in enumerated(rng, 12, nz=4):
        search = Search(std, Settings(), engine=FailingEngine(honest_engine(std, "sparse")))
        out = search.run(None, 1e-7, None)
        used += search.solver.stats[f"{method}_qp"]
        if not np.isfinite(opt):
            assert out.status == "infeasible"
            continue
        assert out.status == "optimal", out.message
        assert out.bound <= opt + tol(opt) and abs(out.objective - opt) <= tol(opt)
        assert max(std.residuals(out.x).values()) <= 1e-5
    assert used > 20


def test_a_node_qp_stopped_at_the_cutoff_certifies_its_bound():
    """``cutoff_stop``: a sparse-engine node QP whose dual objective reaches the caller's cutoff
    ends there ("cutoff") with a bound at or above the cutoff and never above Clarabel's optimum
    over the box (any bound holds for an infeasible box); a cutoff above the optimum never
    stops it; the next full solve, from the stopped working set, is the box's optimum; the
    search with the stop, and with the root given the starts' cutoff (``root_cutoff``), finds
    the enumerated optimum."""
    from contactmip.mip.bnb import Session

    rng = np.random.default_rng(97)
    stopped = full = 0
    for std, ref, _ in feasible_relaxations(rng, count=25):
        ns = NodeSolver(std, qp_engine="sparse", cutoff_stop=0.0)
        ints = np.flatnonzero(std.integer)
        for _ in range(6):
            lb, ub = std.lb.copy(), std.ub.copy()
            fix = rng.random(ints.size) < 0.6
            lb[ints[fix]] = ub[ints[fix]] = rng.integers(0, 2, int(fix.sum()))
            rel = solve_relaxation(std, lb=lb, ub=ub)
            opt = rel.objective if rel.status == "optimal" else np.inf
            base = ref.objective if np.isinf(opt) else opt
            scale = 1.0 + abs(base)
            for cutoff in (base - 0.3 * scale, base - 1e-3 * scale, base + 1e-3 * scale):
                sol = ns.solve(lb, ub, None, cutoff=cutoff)
                if sol.status == "cutoff":
                    stopped += 1
                    assert sol.bound >= cutoff
                    assert sol.bound <= opt + 1e-7 * scale
                    assert cutoff < opt  # above the optimum no bound can reach it
            if np.isfinite(opt):
                sol = ns.solve(lb, ub, None, tol=1e-9, refine=6)
                assert sol.status == "optimal" and sol.bound <= opt + 1e-7 * scale
                assert sol.bound >= opt - 1e-4 * scale
                full += 1
        best = enumerate_optimum(std)
        res = solve(std, "bnb", gap=1e-6, settings={"qp_engine": "sparse", "cutoff_stop": 0.0,
                                                     "propagate": 3})
        # a start before the root, so that the root has a cutoff
        ses = Session(std, {"qp_engine": "sparse", "cutoff_stop": 0.0, "root_cutoff": True,
                            "propagate": 3})
        rooted = ses.solve(gap=1e-6, mode_starts=[rng.integers(0, 2, ints.size).astype(float)])
        for r in (res, rooted):
            if np.isfinite(best):
                assert r.status == "optimal"
                assert r.objective == pytest.approx(best, rel=1e-6, abs=1e-8)
                assert r.bound <= best + tol(best)
    assert stopped >= 30 and full >= 30
