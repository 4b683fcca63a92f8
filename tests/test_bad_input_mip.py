"""Bad input to `contactmip mip solve`, the model files and the Model API: each is a typed error
naming what is wrong (exit 2 from the command), raised before any solve; fuzzed LP text either
fails with a ModelError or reads back to the same model after writing."""
import os
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contactmip.mip import Model, ModelError
from contactmip.mip.io import read_model, write_model
from cli_runner import run_cli

GOOD_LP = "Minimize\n obj: x + 2 y\nSubject To\n c: x + y >= 1\nBinaries\n y\nEnd\n"
MPS = "NAME t\nROWS\n N obj\n G c1\n L c2\n E c3\nCOLUMNS\n"



# argv (FILE is replaced by a file holding `text`, with the suffix of its name) -> fragment
CLI = [
    (["--backend", "foo"], GOOD_LP, "invalid choice: 'foo'"),
    (["--gap", "nan"], GOOD_LP, "--gap: 'nan' is not a finite number"),
    (["--gap", "-1"], GOOD_LP, "--gap: -1 is not a relative gap"),
    (["--gap", "1"], GOOD_LP, "--gap: 1 is not a relative gap"),
    (["--time-limit", "0"], GOOD_LP, "--time-limit: 0 is outside [0.001, 1000000000.0]"),
    (["--time-limit", "-5"], GOOD_LP, "--time-limit: -5 is outside"),
    (["--time-limit", "1e308"], GOOD_LP, "--time-limit: 1e+308 is outside"),
    (["--time-limit", "inf"], GOOD_LP, "--time-limit: 'inf' is not a finite number"),
    (["--time-limit", "abc"], GOOD_LP, "--time-limit: 'abc' is not a number"),
    (["--threads", "0"], GOOD_LP, "--threads: 0 must be at least 1"),
    (["--threads", "1.5"], GOOD_LP, "--threads: '1.5' is not an integer"),
    (["--tighten", "lp"], GOOD_LP, "unrecognized arguments: --tighten"),
    (["--solution", "/proc/nope/x.json"], GOOD_LP, "not writable"),
    (["--solution", "{tmp}"], GOOD_LP, "is a folder"),
    ([], "Minimize\n obj: x + nan y\nEnd\n", "m.lp:2: 'nan' is neither a finite number"),
    ([], "Minimize\n obj: x\nSubject To\n c: x 3 y >= 2\nEnd\n", "m.lp:4: expected + or -"),
    ([], "Minimize\n obj: x\n", "missing End"),
    ([], "", "missing End"),
    ([], MPS + " x obj 1 c1 abc\nENDATA\n", "m.mps:8: 'abc' is not a number"),
    ([], "plain text\n", "unsupported MPS section"),
]


@pytest.mark.parametrize("argv, text, fragment", CLI)
def test_mip_solve_refuses(argv, text, fragment, tmp_path, capsys):
    name = "m.mps" if text.startswith("NAME") or text == "plain text\n" else "m.lp"
    path = tmp_path / name
    path.write_text(text)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, err = run_cli(["mip", "solve", str(path), *argv], capsys)
    assert code == 2 and fragment in err and "Traceback" not in err


@pytest.mark.parametrize("path, fragment", [
    ("missing.lp", "missing.lp: cannot read"), (".", "unknown model file type"),
    ("model.txt", "unknown model file type"), ("dir.lp", "Is a directory"),
    ("trunc.lp.gz", "cannot read"), ("plain.mps.gz", "Not a gzipped file"),
    ("binary.lp", "cannot read"),
])
def test_mip_solve_refuses_unreadable_files(path, fragment, tmp_path, capsys):
    import gzip
    (tmp_path / "dir.lp").mkdir()
    raw = gzip.compress(GOOD_LP.encode() * 50)
    (tmp_path / "trunc.lp.gz").write_bytes(raw[: len(raw) // 2])
    (tmp_path / "plain.mps.gz").write_text(MPS)
    (tmp_path / "binary.lp").write_bytes(bytes(range(256)))
    code, err = run_cli(["mip", "solve", str(tmp_path / path)], capsys)
    assert code == 2 and fragment in err and "Traceback" not in err


def test_json_errors_are_one_json_line(tmp_path, capsys):
    import json
    path = tmp_path / "m.lp"
    path.write_text("Minimize\n obj: 3x\nEnd\n")
    code, out = run_cli(["mip", "solve", str(path), "--json"], capsys)
    assert code == 2
    msg = json.loads(out.strip())
    assert msg["status"] == "error" and "'3x' is not a name" in msg["message"]


def test_solution_is_written_for_a_good_file(tmp_path, capsys):
    import json
    path = tmp_path / "m.lp"
    path.write_text(GOOD_LP)
    sol = tmp_path / "new" / "sol.json"
    code, _ = run_cli(["mip", "solve", str(path), "--solution", str(sol)], capsys)
    assert code == 0
    assert json.loads(sol.read_text()) == {"x": 1.0, "y": 0.0}  # x + 2y, x + y >= 1, y binary


def test_the_entry_point_prints_no_traceback(tmp_path):
    path = tmp_path / "m.lp"
    path.write_text("Minimize\n obj: x + nan y\nEnd\n")
    proc = subprocess.run([sys.executable, "-m", "contactmip", "mip", "solve", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"contactmip mip: error: {path}:2: 'nan' is neither a finite number nor a variable name"]


# -- model files --------------------------------------------------------------------------------
LP_ROWS = [
    ("Minimize\n obj: x + nan y\nEnd\n", ":2: 'nan' is neither a finite number nor a variable"),
    ("Minimize\n obj: x\nSubject To\n c: x 3 y >= 2\nEnd\n", ":4: expected + or - before '3'"),
    ("Minimize\n obj: x\nSubject To\n c: x >= 2 y\nEnd\n", ":4: row 'c': unexpected 'y'"),
    ("Minimize\n obj: x * y\nEnd\n", ":2: expected + or - before '*'"),
    ("Minimize\n obj: inf x\nEnd\n", ":2: coefficient 'inf' is not finite"),
    ("Minimize\n obj: 1e31 x\nEnd\n", ":2: coefficient '1e31' is not finite"),
    ("Minimize\n obj: 3x\nEnd\n", ":2: '3x' is not a name"),
    ("Minimize\n obj: x + .5y\nEnd\n", ":2: '.5y' is not a name"),
    ("Minimize\n obj: x + bounds\nEnd\n", ":2: 'bounds' is a keyword"),
    ("Minimize\n obj: x\nSubject To\n c: x >= 1\n c: x <= 2\nEnd\n", ":5: row 'c' is defined twice"),
    ("Minimize\n obj: x\nMaximize\n obj: y\nEnd\n", ":3: a second objective section"),
    ("Minimize\n obj: x\nBounds\n x >= inf\nEnd\n", ":4: bound >= inf of 'x' leaves no value"),
    ("Minimize\n obj: x\nBounds\n x <= -inf\nEnd\n", ":4: bound <= -inf of 'x' leaves no value"),
    ("Minimize\n obj: x\nBounds\n x >= 1 y <= 2\nEnd\n", ":4: bound of 'x': unexpected 'y'"),
    ("Minimize\n obj: x\nSubject To\n c: x >= inf\nEnd\n", ":4: row 'c': no value satisfies"),
    ("Minimize\n obj: x\nSubject To\n c: 3 <= x <= 1\nEnd\n", ":4: row 'c': no value satisfies"),
    ("Minimize\n obj: x\nSubject To\n 1: x >= 1\nEnd\n", ":4: expected a row name, found '1'"),
    ("Minimize\n obj: [ x ^2 ] / 0\nEnd\n", ":2: a quadratic term is divided by a positive"),
    ("Minimize\n obj: [ x ^2 y ^2 ] / 2\nEnd\n", ":2: expected + or - before 'y' in a quadratic"),
    ("Minimize\n obj: [ x ^3 ] / 2\nEnd\n", ":2: only squares"),
    ("Minimize\n obj: x\nBinaries\n 3\nEnd\n", ":4: expected a variable name, found '3'"),
    ("Minimize\n obj: x\nGenerals\n <=\nEnd\n", ":4: expected a variable name, found '<='"),
    ("Minimize\n obj: x\nSubject To\n c: >= 1\nEnd\n", ":4: row 'c' has no terms"),
]
MPS_ROWS = [
    (MPS + " x obj 1 c1 1e30\nENDATA\n", ":8: coefficient '1e30' is not finite"),
    (MPS + " x obj nan\nENDATA\n", ":8: 'nan' is NaN"),
    (MPS + " x obj 1\nQUADOBJ\n x x inf\nENDATA\n", ":10: coefficient 'inf' is not finite"),
    (MPS + " x obj 1\nRHS\n RHS obj inf\nENDATA\n", ":10: RHS of row 'obj' is inf"),
    (MPS + " x obj 1 c1 1\nRHS\n RHS c1 inf\nENDATA\n", ":10: RHS of row 'c1' is inf"),
    (MPS + " x obj 1 c3 1\nRHS\n RHS c3 -1e40\nENDATA\n", ":10: RHS of row 'c3' is -inf"),
    (MPS + " x obj 1 c3 1\nRANGES\n RNG c3 inf\nENDATA\n", ":10: RANGES of row 'c3' is inf"),
    (MPS + " x obj 1\nBOUNDS\n LO BND x inf\nENDATA\n", ":10: bound LO inf of column 'x'"),
    (MPS + " x obj 1\nBOUNDS\n UP BND x -inf\nENDATA\n", ":10: bound UP -inf of column 'x'"),
    (MPS + " x obj 1\nBOUNDS\n FX BND x 1e99\nENDATA\n", ":10: bound FX inf of column 'x'"),
    (MPS + " x obj 1 c1\nENDATA\n", ":8: a COLUMNS line is a column and one or two"),
    (MPS + " x obj 1\n", "missing ENDATA"),
]


@pytest.mark.parametrize("text, fragment", LP_ROWS + MPS_ROWS)
def test_malformed_files(text, fragment, tmp_path):
    path = tmp_path / ("bad.mps" if text.startswith("NAME") else "bad.lp")
    path.write_text(text)
    with pytest.raises(ModelError) as err:
        read_model(path)
    assert str(err.value).startswith(str(path)) and fragment in str(err.value)


@pytest.mark.parametrize("text, rows", [
    ("Minimize\n obj: x\nSubject To\n x + y >= 2\n x - y <= 1\nEnd\n", 2),  # unlabelled rows
    ("Minimize\n obj: x\nSubject To\n a: x >= 2 b: y >= 1\nEnd\n", 2),  # labelled, one line
    ("Minimize\n obj: - x + -2 y + 3\nSubject To\n c: x\n + y\n >= 1\nEnd\n", 1),  # continued
])
def test_strict_reader_still_reads_legal_files(text, rows, tmp_path):
    path = tmp_path / "ok.lp"
    path.write_text(text)
    assert read_model(path).m == rows


# -- the Model API ------------------------------------------------------------------------------
def _two_models():
    a, b = Model("plan"), Model("other")
    return a, a.add_vars(2, lb=-1, ub=1, name="x"), b, b.add_vars(3, lb=-1, ub=1, name="y")


def _api_rows():
    a, x, b, y = _two_models()
    z = b.add_vars(2, kind="binary", name="z")
    return [
        (lambda: a.add(y[:2].sum() >= 1), "model 'plan' was given y[0] of model 'other'"),
        (lambda: x + y[:2], "mixes x[0] of model 'plan' with y[0] of model 'other'"),
        (lambda: a.add_cost_squares(y), "model 'plan' was given y[0] of model 'other'"),
        (lambda: a.implies(z, x <= 0), "model 'plan' was given z[0] of model 'other'"),
        (lambda: a.set_bounds(y[:1], ub=0), "model 'plan' was given y[0] of model 'other'"),
        (lambda: a.add_soc(x[0], y[:2]), "mixes x[0] of model 'plan' with y[0]"),
        (lambda: a.add_vars(-1), "shape -1 must be an int or a tuple of ints >= 0"),
        (lambda: a.add_vars((2, -3)), "shape (2, -3) must be"),
        (lambda: a.add_vars(2.5), "shape 2.5 must be"),
        (lambda: a.add_vars("3"), "shape '3' must be"),
        (lambda: a.add_vars(2, lb=np.nan), "NaN bound"),
        (lambda: a.add_vars(2, ub=[0.0, np.nan]), "NaN bound"),
        (lambda: a.add_vars(2, lb=np.inf), "lower bound of +inf"),
        (lambda: a.add_vars(2, ub=-np.inf), "upper bound of -inf"),
        (lambda: a.add_vars(2, lb=[0, 1, 2]), "do not fit the shape (2,)"),
        (lambda: a.add_vars(2, lb=1, ub=0), "lower bound 1.0 > upper bound 0.0"),
        (lambda: a.add_vars(2, kind="real"), "unknown variable kind 'real'"),
        (lambda: a.set_bounds(x, lb=np.inf), "lower bound of +inf"),
        (lambda: a.set_bounds(x, ub=[np.nan, 1]), "NaN value"),
        (lambda: a.add(x <= np.array([1.0, np.nan])), "NaN"),
        (lambda: a.add_cost_squares(x, weight=np.inf), "NaN or infinite"),
        (lambda: a.add_cost_squares(x, weight=[1, 2, 3]), "expected a number or 2 numbers"),
        (lambda: a.add_cost_constant("one"), "cost constant must be a number"),
        (lambda: a.add_cost_constant(np.nan), "cost constant must be finite"),
        (lambda: a.implies(x, x <= 0), "must be binary"),
        (lambda: a.compile("fast"), "tighten must be one of none, propagate, lp, probe"),
    ]


@pytest.mark.parametrize("k", range(len(_api_rows())))
def test_model_api_refuses(k):
    call, fragment = _api_rows()[k]
    with pytest.raises(ModelError) as err:
        call()
    assert fragment in str(err.value)


def test_a_refused_row_leaves_the_model_unchanged():
    a, x, b, y = _two_models()
    a.add(x.sum() >= 0)
    with pytest.raises(ModelError):
        a.add(y[:2].sum() >= 1)  # before, this constrained x[0] + x[1] >= 1
    std = a.compile()
    assert std.m == 1 and std.lo.tolist() == [0.0]


# -- fuzzed LP text -----------------------------------------------------------------------------
NAMES = ["x", "y", "z_1", "w(2)"]
TOKENS = NAMES + ["2", "-3.5", "1e3", "0", "+", "-", "*", "^", "[", "]", "/", "<=", ">=", "=",
                  "<", ">", ":", "c1:", "obj:", "free", "inf", "-inf", "nan", "3x", "1e40", "\\"]
HEADS = ["Minimize", "Maximize", "Subject To", "Bounds", "Generals", "Binaries", "End"]


def _term(draw, names=NAMES):
    coef = draw(st.sampled_from(["", "2 ", "0.5 ", "3 ", "1e-3 "]))
    return coef + draw(st.sampled_from(names))


@st.composite
def lp_like(draw):
    """Valid LP text (objective, rows, bounds, integers), optionally with a few tokens
    replaced, inserted or deleted."""
    def signed_terms(k):
        return " ".join(("" if i == 0 else draw(st.sampled_from(["+ ", "- "]))) + _term(draw)
                        for i in range(k))
    lines = [draw(st.sampled_from(["Minimize", "Maximize"])),
             " obj: " + signed_terms(draw(st.integers(0, 4)))
             + draw(st.sampled_from(["", " + [ x ^2 + 2 x * y + y ^2 ] / 2", " + 4"]))]
    lines.append("Subject To")
    for r in range(draw(st.integers(0, 3))):
        sense = draw(st.sampled_from(["<=", ">=", "="]))
        lines.append(f" r{r}: {signed_terms(draw(st.integers(1, 3)))} {sense} "
                     f"{draw(st.sampled_from(['1', '-2.5', '0']))}")
    if draw(st.booleans()):
        lines.append(" rg: -1 <= x - y <= 3")
    if draw(st.booleans()):
        lines.append(draw(st.sampled_from([" q: [ x ^2 + y ^2 ] <= 4", " q: x + [ y ^2 ] <= 1"])))
    lines.append("Bounds")
    for name in draw(st.lists(st.sampled_from(NAMES), max_size=3, unique=True)):
        lines.append(draw(st.sampled_from([f" {name} free", f" -2 <= {name} <= 5",
                                           f" {name} >= -1", f" {name} <= 4", f" {name} = 1"])))
    for head in ("Generals", "Binaries"):
        if draw(st.booleans()):
            lines += [head, " " + draw(st.sampled_from(NAMES))]
    lines.append("End")
    words = [w for line in lines for w in (line.split() + ["\n"])]
    for _ in range(draw(st.integers(0, 3))):  # mutations
        k = draw(st.integers(0, len(words)))
        op = draw(st.sampled_from(["replace", "insert", "delete"]))
        tok = draw(st.sampled_from(TOKENS + HEADS + ["\n"]))
        if op == "insert" or k == len(words):
            words.insert(k, tok)
        elif op == "replace":
            words[k] = tok
        else:
            del words[k]
    return " ".join(words).replace(" \n ", "\n").replace(" \n", "\n")


random_text = st.lists(st.lists(st.sampled_from(TOKENS), max_size=8), max_size=8).map(
    lambda lines: "Minimize\n" + "\n".join(" ".join(ln) for ln in lines) + "\nEnd\n")


def _same_model(a, b, rng):
    """Same columns, bounds, integrality; same objective and row violations at random points."""
    assert a.n == b.n
    np.testing.assert_array_equal(a.lb, b.lb)
    np.testing.assert_array_equal(a.ub, b.ub)
    np.testing.assert_array_equal(a.integer, b.integer)
    for _ in range(5):
        x = rng.uniform(-3, 3, a.n)
        assert np.isclose(a.objective(x), b.objective(x), rtol=1e-9, atol=1e-9)
        assert np.isclose(a.residuals(x)["rows"], b.residuals(x)["rows"], rtol=1e-9, atol=1e-12)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(lp_like(), random_text))
def test_fuzzed_lp_text_is_an_error_or_round_trips(text):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "f.lp")
        with open(path, "w") as f:
            f.write(text)
        try:
            std = read_model(path)
        except ModelError as err:
            assert str(err).startswith(path)
            return
        if std.cones:  # a cone is written with auxiliary columns: it reads back, larger
            write_model(std, os.path.join(d, "g.lp"))
            assert read_model(os.path.join(d, "g.lp")).n > std.n
            return
        again = os.path.join(d, "g.lp")
        write_model(std, again)
        _same_model(std, read_model(again), np.random.default_rng(0))
