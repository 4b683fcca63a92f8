"""The model layer: big-M from interval arithmetic against hand-computed values, bound
tightening, typed errors, warm starts."""
import numpy as np
import pytest

from contactmip.mip import Model, ModelError, UnboundedBigMError, solve


def test_bigm_from_interval_arithmetic_hand_computed():
    m = Model()
    x = m.add_vars(1, lb=-1, ub=2, name="x")
    y = m.add_vars(1, lb=0, ub=3, name="y")
    z = m.add_vars(1, kind="binary", name="z")
    f = 2 * x - y + 1  # range [2*-1 - 3 + 1, 2*2 - 0 + 1] = [-4, 5]
    m.implies(z, f == 0, name="eq")
    std = m.compile()
    # hi side: f <= 5 (1 - z)  ->  2x - y + 5z <= 4 ; lo side: -f <= 4 (1 - z) -> -2x + y + 4z <= 5
    np.testing.assert_allclose(std.bigm.M, [5.0, 4.0])
    rows = std.A.toarray()
    np.testing.assert_allclose(rows, [[2, -1, 5], [-2, 1, 4]])
    np.testing.assert_allclose(std.hi, [4.0, 5.0])
    assert np.all(np.isneginf(std.lo))


def test_bigm_when_zero_and_complementarity():
    m = Model()
    f = m.add_vars(2, lb=0, ub=[4, 6], name="f")
    g = m.add_vars(2, lb=0, ub=[3, 1], name="g")
    z = m.complementarity(f, g)
    std = m.compile()
    # z = 1 => f <= 0 (M = ub f); z = 0 => g <= 0 (M = ub g)
    np.testing.assert_allclose(sorted(std.bigm.M), sorted([4, 6, 3, 1]))
    # every binary assignment that is feasible has f_i * g_i = 0
    r = solve(m, "scip")
    assert r.status == "optimal"
    m.add_cost_squares(f - np.array([2.0, 0.5]))
    m.add_cost_squares(g - np.array([1.0, 0.9]))
    r = solve(m, "scip", gap=1e-8)
    fv, gv = r.value(f), r.value(g)
    assert np.all(np.abs(fv * gv) <= 1e-6)
    # optimum by hand: pair 0 -> keep f=2 (cost 1 from g) vs g=1 (cost 4): f; pair 1 -> g=0.9 (0.25)
    np.testing.assert_allclose(fv, [2, 0], atol=1e-5)
    np.testing.assert_allclose(gv, [0, 0.9], atol=1e-5)
    assert r.value(z)[0] == 0 and r.value(z)[1] == 1


def test_unbounded_variable_in_bigm_is_a_typed_error_naming_it():
    m = Model()
    x = m.add_vars(3, lb=[-1, -np.inf, -1], ub=1, name="force")
    z = m.add_vars(1, kind="binary")
    with pytest.raises(UnboundedBigMError, match=r"force\[1\]"):
        m.implies(z, x.sum() >= 0)  # needs a lower bound on force[1]
    m.implies(z, x[0] + x[2] <= 0)  # fine: bounded


def test_bad_input_errors():
    m = Model()
    x = m.add_vars(3, lb=-1, ub=1)
    with pytest.raises(ModelError, match="NaN"):
        m.add(x <= np.array([1.0, np.nan, 2.0]))
    with pytest.raises(ModelError, match="sizes"):
        m.add(x[:2] + x <= 1)
    with pytest.raises(ModelError, match="columns"):
        m.add(np.ones((2, 4)) @ x <= 1)
    with pytest.raises(ModelError, match="NaN or infinite"):
        m.add(np.array([[1.0, np.inf, 0]]) @ x <= 1)
    with pytest.raises(ModelError, match="lower bound"):
        m.add_vars(2, lb=1, ub=0)
    with pytest.raises(ModelError, match="not convex"):
        m.add_cost_quadform(x, -np.eye(3))
    with pytest.raises(ModelError, match="binary"):
        m.implies(x[0], x[1] <= 0)
    with pytest.raises(TypeError):
        if x[0] == x[1]:
            pass
    other = Model()
    y = other.add_vars(5)
    with pytest.raises(ModelError, match="another model"):
        m.add(y <= 1)


def test_propagation_and_lp_shrink_M():
    m = Model()
    x = m.add_vars(1, lb=-100, ub=100, name="x")
    y = m.add_vars(1, lb=-10, ub=10, name="y")
    z = m.add_vars(1, kind="binary")
    m.add(x + y <= 1)
    m.add(x - y <= 1)
    m.implies(z, x <= 0)
    m.add_cost_squares(x - 3)
    m.add_cost_squares(z - 0.3)
    M = {t: m.compile(t).bigm.M[0] for t in ("none", "propagate", "lp")}
    assert M["none"] == pytest.approx(100)
    assert M["propagate"] == pytest.approx(11, abs=1e-6)  # x <= 1 - y <= 11
    assert M["lp"] == pytest.approx(1, abs=1e-5)  # x <= 1 from adding the two rows
    objs = [solve(m, "scip", gap=1e-8, tighten=t).objective for t in M]
    np.testing.assert_allclose(objs, objs[0], rtol=1e-6)


def test_propagation_fixes_implied_binaries_and_detects_infeasibility():
    m = Model()
    x = m.add_vars(1, lb=2, ub=5)
    z = m.add_vars(1, kind="binary")
    m.implies(z, x <= 1)  # x >= 2 so z must be 0
    std = m.compile("propagate")
    assert std.ub[z.idx[0]] == 0
    m.add(z >= 1)
    r = solve(m, "scip", tighten="propagate")
    assert r.status == "infeasible" and "presolve" in r.message


def test_warm_start_binaries_only_is_completed_and_accepted():
    rng = np.random.default_rng(0)
    m = Model()
    z = m.add_vars(6, kind="binary", name="z")
    x = m.add_vars(6, lb=-3, ub=3, name="x")
    m.implies(z, x >= 0.5)
    m.implies(z, x <= -0.5, when=0)
    target = rng.normal(size=6)
    m.add_cost_squares(x - target)
    guess = (target > 0).astype(float)
    r = solve(m, "scip", warm_start={z: guess})
    assert r.warm_start == "accepted" and r.status == "optimal"
    np.testing.assert_array_equal(r.value(z), guess)
    bad = solve(m, "scip", warm_start=np.full(m.n, 7.0))
    assert bad.warm_start == "infeasible" and bad.status == "optimal"
    with pytest.raises(ModelError, match="entries"):
        solve(m, "scip", warm_start=np.zeros(3))


def test_vectorised_building_has_no_per_element_objects():
    m = Model()
    x = m.add_vars((200, 20), lb=-1, ub=1)
    A = np.random.default_rng(0).normal(size=(20, 20))
    m.add(A @ x[0] <= 1)  # matrix times a row of x
    m.add(x.sum(axis=1) <= 3)
    std = m.compile()
    assert std.m == 220 and std.A.nnz == 400 + 4000



def test_soc_stack_holds_each_cone_in_second_order_form():
    # mixed plain and rotated cones of several sizes: a point is inside a cone exactly when
    # its stacked second-order row block is, and the stacked residual is 0 there
    rng = np.random.default_rng(3)
    m = Model("cones")
    x = m.add_vars(5, lb=-3, ub=3)
    kinds = []
    for k in range(12):
        d = int(rng.integers(1, 4))
        W = rng.normal(size=(d + 2, 5))
        if k % 2:
            m.add_rsoc(W[0] @ x + 2.0, W[1] @ x + 2.0, W[2:] @ x)
        else:
            m.add_soc(W[0] @ x + 3.0, W[1:] @ x)
        kinds.append(k % 2)
    std = m.compile()
    G, h, sizes = std.soc_stack()
    assert sizes == [c.G.shape[0] for c in std.cones] and G.shape == (sum(sizes), std.n)
    inside = outside = 0
    for _ in range(300):
        p = rng.uniform(-1.5, 1.5, std.n)
        v = G @ p + h
        start = 0
        for cone, k in zip(std.cones, sizes):
            stacked = np.linalg.norm(v[start + 1:start + k]) <= v[start]
            w = cone.G @ p[:cone.G.shape[1]] + cone.h
            if cone.kind == "rsoc":
                direct = w[0] >= 0 and w[1] >= 0 and w[2:] @ w[2:] <= w[0] * w[1]
            else:
                direct = np.linalg.norm(w[1:]) <= w[0]
            assert stacked == direct
            inside += direct
            outside += not direct
            start += k
    assert inside > 100 and outside > 100 and set(kinds) == {0, 1}
