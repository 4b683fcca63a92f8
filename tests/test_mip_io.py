"""MPS and LP files: round trips, and cross-checks against SCIP's, HiGHS' and Gurobi's readers."""
import numpy as np
import pytest

from contactmip.mip import Model, ModelError, backend_available, solve
from contactmip.mip.convex import solve_relaxation
from contactmip.mip.io import read_model, write_model

SUFFIXES = ["mps", "lp", "mps.gz", "lp.gz"]


def miqp():
    """Binaries with big-M (implies, complementarity), general integers, free, ranged rows."""
    m = Model("miqp")
    x = m.add_vars(4, lb=-2, ub=3, name="x")
    z = m.add_vars(4, kind="binary", name="z")
    n = m.add_vars(2, lb=[-4, 1], ub=[6, 9], kind="integer", name="n")
    f = m.add_vars(2, name="free")
    s = m.add_vars(2, lb=0, ub=5, name="s")
    m.implies(z, x <= 0.5)
    m.complementarity(s, x[:2] + 2.0)
    m.add(x.sum() + n.sum() >= 1.5, "sum")
    r = x[2] + f[0] - f[1]
    m.add(r <= 2.5, "range")
    m.add(r >= -1.25, "range")
    m.add(f[0] + 0.5 * f[1] == 0.75, "eq")
    m.add_cost_squares(x - np.array([0.7, -0.4, 1.3, 0.2]), [2.0, 1.0, 0.5, 3.0])
    m.add_cost_squares(f - x[:2] + 0.1)
    m.add_cost_linear(0.3 * z + 0.1)
    m.add_cost_linear(np.array([0.7, -0.2]) @ n)
    m.add_cost_constant(-4.0)
    return m.compile()


def miqcqp():
    """Cones (add_soc, add_rsoc) with binaries and integers."""
    m = Model("miqcqp")
    x = m.add_vars(3, lb=-3, ub=3, name="x")
    z = m.add_vars(3, kind="binary", name="z")
    k = m.add_vars(1, lb=-2, ub=4, kind="integer", name="k")
    t = m.add_vars(1, lb=0, ub=20, name="t")
    m.implies(z, x >= 0.5)
    m.add(z.sum() >= 1)
    m.add_soc(t[0], x - np.array([1.0, -1.0, 0.5]), "soc")
    m.add_rsoc(t[0] + 1.0, 2.0 * k[0] + 5.0, x[:2] * 1.5, "rsoc")
    m.add_cost_squares(x[2] - k[0] + 0.3)
    m.add_cost_squares(x - np.array([2.0, 1.0, -1.0]), 0.5)  # keeps the cones' optimum off the apex
    m.add_cost_linear(t + 0.2 * z.sum())
    m.add_cost_constant(1.5)
    return m.compile()


def milp():
    """Linear cost, general integers with bounds, ranged and free-bounded columns."""
    m = Model("milp")
    x = m.add_vars(3, lb=[-np.inf, -1, 0], ub=[4, np.inf, 2.5], name="x")
    n = m.add_vars(2, lb=[-3, 0], ub=[5, np.inf], kind="integer", name="n")
    m.add(x.sum() + 2 * n[0] - n[1] >= -2, "a")
    m.add(x[0] - x[1] + n.sum() <= 7.5, "b")
    m.add(x[0] + x[1] <= 3, "c")
    m.add(x[0] + x[1] >= -2.5, "c")
    m.add(n[1] - x[2] >= 0.5, "d")
    m.add_cost_linear(np.array([1.0, 2.0, -1.0]) @ x + np.array([-1.5, 0.5]) @ n)
    m.add_cost_constant(2.25)
    return m.compile()


MODELS = {"miqp": miqp, "miqcqp": miqcqp, "milp": milp}


@pytest.fixture(scope="module")
def models():
    built = {k: f() for k, f in MODELS.items()}
    return {k: (std, solve(std, "scip", gap=1e-9).objective) for k, std in built.items()}


def close(a, b, tol=1e-6):
    return abs(a - b) <= tol * max(1.0, abs(a))


@pytest.mark.parametrize("suffix", SUFFIXES)
@pytest.mark.parametrize("name", sorted(MODELS))
def test_round_trip(models, tmp_path, name, suffix):
    std, best = models[name]
    path = tmp_path / f"{name}.{suffix}"
    write_model(std, path)
    back = read_model(path)
    n = std.n
    assert back.n == n + sum(c.G.shape[0] for c in std.cones)  # cones add y = G x + h columns
    assert back.integer.sum() == std.integer.sum()
    assert (back.integer[:n] == std.integer).all()
    assert np.array_equal(back.lb[:n], std.lb) and np.array_equal(back.ub[:n], std.ub)
    assert [c.kind for c in back.cones] == [c.kind for c in std.cones]
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.normal(size=back.n) * 3
        assert abs(back.objective(x) - std.objective(x[:n])) <= 1e-9 * max(1, abs(std.objective(x[:n])))
    brackets = "[]" if "mps" in suffix else "()"
    assert back.names(0) == std.names(0).replace("[", brackets[0]).replace("]", brackets[1])
    assert len({back.names(j) for j in range(back.n)}) == back.n
    assert close(solve(back, "scip", gap=1e-9).objective, best)
    if backend_available("gurobi") and back.n <= 200:
        assert close(solve(back, "gurobi", gap=1e-9).objective, best)
    again = tmp_path / f"again.{suffix}"  # a second trip is stable: names and columns kept
    write_model(back, again)
    twice = read_model(again)
    assert [twice.names(j) for j in range(back.n)] == [back.names(j) for j in range(back.n)]
    assert close(twice.objective(np.ones(twice.n)), back.objective(np.ones(back.n)), 1e-12)


@pytest.mark.parametrize("suffix", ["mps", "lp"])
@pytest.mark.parametrize("name", sorted(MODELS))
def test_scip_reads_our_files(models, tmp_path, name, suffix):
    import pyscipopt
    std, best = models[name]
    path = tmp_path / f"{name}.{suffix}"
    write_model(std, path)
    m = pyscipopt.Model()
    m.hideOutput()
    m.readProblem(str(path))
    m.setParam("limits/gap", 1e-9)
    m.optimize()
    assert m.getStatus() == "optimal"
    assert close(m.getObjVal(), best)
    assert sum(v.vtype() in ("BINARY", "INTEGER") for v in m.getVars()) >= std.integer.sum()


@pytest.mark.parametrize("suffix", ["mps", "lp"])
@pytest.mark.parametrize("name", ["miqp", "milp"])
def test_highs_reads_our_files(models, tmp_path, name, suffix):
    import highspy
    std, best = models[name]
    path = tmp_path / f"{name}.{suffix}"
    write_model(std, path)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    assert h.readModel(str(path)) == highspy.HighsStatus.kOk
    lp = h.getLp()
    assert lp.num_col_ == std.n
    order = [lp.col_names_.index(back) for back in
             (read_model(path).names(j) for j in range(std.n))]
    assert np.array_equal(np.array(lp.col_lower_)[order], std.lb)
    assert np.array_equal(np.array(lp.col_upper_)[order], std.ub)
    assert close(lp.offset_, std.qp()[2])
    if name == "milp":  # HiGHS solves MILPs: same optimum
        h.setOptionValue("mip_rel_gap", 1e-9)
        h.run()
        assert close(h.getInfo().objective_function_value, best)
    else:  # HiGHS has no MIQP: compare the continuous relaxation (a QP) with Clarabel's
        h.changeColsIntegrality(lp.num_col_, np.arange(lp.num_col_, dtype=np.int32),
                                np.zeros(lp.num_col_, dtype=np.uint8))
        h.run()
        assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
        assert close(h.getInfo().objective_function_value, solve_relaxation(std).objective, 1e-5)


@pytest.mark.skipif(not backend_available("gurobi"), reason="gurobipy not installed")
@pytest.mark.parametrize("name", sorted(MODELS))
def test_gurobi_reads_our_files(models, tmp_path, name):
    import gurobipy as gp
    std, best = models[name]
    env = gp.Env(empty=True)
    env.setParam("OutputFlag", 0)
    env.start()
    suffixes = ["mps"] + (["lp"] if std.qp()[2] == 0 else [])  # Gurobi's LP reader takes an
    for suffix in suffixes:  # objective constant for a variable name: checked on MPS only
        path = tmp_path / f"{name}.{suffix}"
        write_model(std, path)
        g = gp.read(str(path), env=env)
        g.Params.MIPGap = 1e-9
        g.optimize()
        assert g.Status == gp.GRB.OPTIMAL
        assert close(g.ObjVal, best)
        g.dispose()
    env.dispose()


@pytest.mark.parametrize("suffix", ["mps", "lp"])
def test_reads_files_written_by_scip(tmp_path, suffix):
    """SCIP has no quadratic objective: it writes an epigraph row, which we read as a cone."""
    import pyscipopt as ps
    m = ps.Model("scipmade")
    m.hideOutput()
    x = m.addVar("x", lb=-2, ub=3)
    y = m.addVar("y", lb=None)
    n = m.addVar("n", vtype="I", lb=-5, ub=7)
    b = m.addVar("b", vtype="B")
    u = m.addVar("u", lb=None)
    m.addCons(ps.scip.ExprCons(x + y + n, lhs=-1, rhs=4), name="rg")
    m.addCons(x - y + 3 * b >= 1.5, name="lin")
    m.addCons(u >= (x - 0.5) ** 2 + x * y + 2 * y * y + (n - 0.3 * b) ** 2, name="epi")
    m.setObjective(u + 0.5 * n - b)
    m.addObjoffset(2.5)
    path = tmp_path / f"scip.{suffix}"
    m.writeProblem(str(path))
    m.setParam("limits/gap", 1e-9)
    m.optimize()
    std = read_model(path)
    assert std.integer.sum() == 2 and len(std.cones) == 1
    assert std.names(std.integer.nonzero()[0][0]) in ("n", "b")
    assert close(solve(std, "scip", gap=1e-9).objective, m.getObjVal())


def write(tmp_path, text, suffix="mps"):
    path = tmp_path / f"bad.{suffix}"
    path.write_text(text)
    return path


MPS_HEAD = "NAME t\nROWS\n N obj\n G c1\nCOLUMNS\n"


def test_mps_conventions(tmp_path):
    """Marker integers without bounds are binary; OBJSENSE MAX negates; RANGES on E rows."""
    head = MPS_HEAD.replace(" G c1", " E c1\n L c2").replace("ROWS", "OBJSENSE\n MAX\nROWS")
    text = head + (
        " MARKER 'MARKER' 'INTORG'\n a obj 1 c1 1\n b obj 2 c2 1\n"
        " MARKER 'MARKER' 'INTEND'\n c obj 1 c1 1\n"
        "RHS\n RHS obj 5 c1 2\n RHS c2 8\nRANGES\n RNG c1 -1.5\n RNG c2 3\n"
        "BOUNDS\n UP BND b 4\n MI BND c\nENDATA\n")
    std = read_model(write(tmp_path, text))
    assert std.ub.tolist() == [1.0, 4.0, np.inf] and std.lb[2] == -np.inf
    assert std.integer.tolist() == [True, True, False]
    assert std.lo.tolist() == [0.5, 5.0] and std.hi.tolist() == [2.0, 8.0]
    assert std.q.tolist() == [-1.0, -2.0, -1.0] and std.c0 == 5.0  # max (x - 5) = -min(5 - x)


@pytest.mark.parametrize("text, message", [
    (MPS_HEAD + " x obj 1 c1 abc\nENDATA\n", ":6: 'abc' is not a number"),
    (MPS_HEAD + " x obj 1 c9 1\nENDATA\n", ":6: column 'x' refers to undeclared row 'c9'"),
    (MPS_HEAD + " x obj 1\nBOUNDS\n UP BND y 1\nENDATA\n", ":8: unknown column 'y'"),
    (MPS_HEAD + " x obj 1\nBOUNDS\n UP BND x -1\nENDATA\n", ":8: column 'x': lower bound 0.0 (the default"),
    (MPS_HEAD + " x obj 1\nSOS\nENDATA\n", ":7: unsupported MPS section 'SOS'"),
    (MPS_HEAD + " x obj 1\n", "missing ENDATA"),
    (MPS_HEAD + " x obj 1\n y obj 1\nQUADOBJ\n x y 1\nENDATA\n", "objective is not convex"),
    (MPS_HEAD.replace("G c1", "E c1") + " x obj 1 c1 1\n y obj 1\nQCMATRIX c1\n x x 1\n y y -1\nENDATA\n",
     "quadratic row 'c1' must be one-sided"),
    (MPS_HEAD.replace("G c1", "L c1") + " x obj 1\n y obj 1\nBOUNDS\n FR BND y\nQCMATRIX c1\n x x 1\n y y -1\nENDATA\n",
     "quadratic row 'c1' is neither a second-order cone pattern nor convex"),
])
def test_malformed_mps(tmp_path, text, message):
    with pytest.raises(ModelError, match=message.replace("(", r"\(")):
        read_model(write(tmp_path, text))


@pytest.mark.parametrize("text, message", [
    ("Minimize\n obj: x + y\nSubject To\n c: x + y >=\nEnd\n", "unexpected end of section"),
    ("Minimize\n obj: x + y\nSubject To\n c: x + y\nEnd\n", ":4: row 'c' has no sense"),
    ("Minimize\n obj: x + [ x * ]\nEnd\n", ":2: expected a variable name, found ']'"),
    ("Minimize\n obj: x\nSubject To\n c: x >= 1\n", "missing End"),
    ("Minimize\n obj: x\nSOS\n s1: x:1\nEnd\n", ":3: unsupported LP section 'SOS'"),
    ("Minimize\n obj: x + [ x ^2 - y ^2 ] / 2\nEnd\n", "objective is not convex"),
    ("Minimize\n obj: x\nBounds\n x <= -2\nEnd\n", ":4: column 'x': lower bound 0.0"),
    ("x + y\nMinimize\n obj: x\nEnd\n", ":1: text before the objective section"),
])
def test_malformed_lp(tmp_path, text, message):
    with pytest.raises(ModelError, match=message.replace("(", r"\(")):
        read_model(write(tmp_path, text, "lp"))


def test_unknown_suffix(tmp_path):
    with pytest.raises(ModelError, match="unknown model file type"):
        read_model(tmp_path / "model.txt")
