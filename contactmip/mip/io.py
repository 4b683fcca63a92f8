"""Read and write model files: free MPS and CPLEX LP (optionally gzipped).

Writing: the cost goes out as ``0.5 x'Px + p.x + const`` (QUADOBJ / ``[ ... ] / 2``), each cone
with auxiliary columns ``y = G x + h`` and one quadratic row ``sum y_i^2 - y_0^2 <= 0`` (SOC,
``y_0 >= 0``) or ``sum y_i^2 - y_0 y_1 <= 0`` (rotated, ``y_0, y_1 >= 0``), as Gurobi and CPLEX
write cones. The objective constant is ``-RHS`` of the objective row in MPS (CPLEX, Gurobi,
SCIP and HiGHS agree) and a trailing constant term in LP (CPLEX, SCIP, HiGHS; Gurobi 14 reads
it as a variable). Ranged rows are RANGES in MPS and two rows (``_lo``, ``_hi``) in LP, since
SCIP rejects ``lo <= expr <= hi``. Rows free on both sides are dropped. Integer columns always
get an explicit lower bound, so the MPS rule "a marker integer without bounds is binary"
(which SCIP, HiGHS and Gurobi all apply) never matters for our files.

Reading: the Hessian is factored (eigh per connected block) into the weighted-squares cost;
quadratic rows become cones (SOC pattern, rotated pattern, or convex ``x'Qx + a'x <= b`` as a
rotated cone with second factor 1). A maximisation is read as minimising the negated cost.
Both readers are strict: a syntax error, a non-finite coefficient or a bound or row that leaves
no value is a :class:`ModelError` naming ``file:line`` (the LP rules are those of SCIP's reader,
see ``_LPParser``).
"""
from __future__ import annotations

import gzip
import re
import zlib
from collections import defaultdict

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .adapters import NotConvex, psd_squares
from .errors import ModelError
from .standard import Cone, StandardForm, VarNames

INF_VALUE = 1e30  # |value| >= this is infinite on read
_LP_KEYWORDS = {"st", "s.t.", "subject", "such", "bounds", "bound", "min", "max", "minimize",
                "maximize", "minimum", "maximum", "binary", "binaries", "bin", "general",
                "generals", "gen", "integer", "integers", "end", "free", "inf", "infinity",
                "nan", "semi", "semis", "semi-continuous", "sos"}


# -- public API -------------------------------------------------------------------------------
def write_model(std: StandardForm, path) -> None:
    """Write ``std`` as MPS or LP, chosen by the suffix (``.mps``, ``.lp``, optionally ``.gz``)."""
    (write_mps if _format(path) == "mps" else write_lp)(std, path)


def read_model(path) -> StandardForm:
    """Read an MPS or LP file, chosen by the suffix (``.mps``, ``.lp``, optionally ``.gz``)."""
    return (read_mps if _format(path) == "mps" else read_lp)(path)


def write_mps(std: StandardForm, path) -> None:
    """Free MPS with markers, RANGES, BOUNDS, QUADOBJ (upper triangle) and QCMATRIX (full)."""
    ex = _Export(std, _mps_name)
    names, rows = ex.cols, ex.row_names
    out = ["NAME contactmip", "OBJSENSE", "    MIN", "ROWS", " N  obj"]
    kinds, rhs, ranges = [], [], []
    for i, (lo, hi) in enumerate(zip(ex.lo, ex.hi)):
        if lo == hi:
            kinds.append("E"); rhs.append(lo)
        elif np.isfinite(hi):
            kinds.append("L"); rhs.append(hi)
            if np.isfinite(lo):
                ranges.append((i, hi - lo))
        else:
            kinds.append("G"); rhs.append(lo)
        out.append(f" {kinds[-1]}  {rows[i]}")
    out.append("COLUMNS")
    A = sp.csc_array(ex.A)
    in_int = False
    for j, name in enumerate(names):
        if bool(ex.integer[j]) != in_int:
            in_int = not in_int
            out.append(f"    MARKER  'MARKER'  '{'INTORG' if in_int else 'INTEND'}'")
        s, e = A.indptr[j], A.indptr[j + 1]
        entries = ([("obj", ex.p[j])] if ex.p[j] or s == e else []) + \
            [(rows[i], v) for i, v in zip(A.indices[s:e], A.data[s:e])]
        out += [f"    {name}  {r}  {_num(v)}" for r, v in entries]
    if in_int:
        out.append("    MARKER  'MARKER'  'INTEND'")
    out.append("RHS")
    if ex.const:
        out.append(f"    RHS  obj  {_num(-ex.const)}")
    out += [f"    RHS  {rows[i]}  {_num(v)}" for i, v in enumerate(rhs) if v]
    if ranges:
        out.append("RANGES")
        out += [f"    RNG  {rows[i]}  {_num(r)}" for i, r in ranges]
    out.append("BOUNDS")
    for j, name in enumerate(names):
        out += [f" {kind} BND  {name}" + (f"  {_num(v)}" if v is not None else "")
                for kind, v in _mps_bounds(ex.lb[j], ex.ub[j], ex.integer[j])]
    P = sp.coo_array(sp.triu(ex.P))
    if P.nnz:
        out.append("QUADOBJ")
        out += [f"    {names[i]}  {names[j]}  {_num(v)}" for i, j, v in _sorted_coo(P)]
    for r, Q in ex.quad_rows:
        out.append(f"QCMATRIX  {rows[r]}")
        out += [f"    {names[i]}  {names[j]}  {_num(v)}" for i, j, v in Q]
    out.append("ENDATA")
    _write_text(path, out)


def write_lp(std: StandardForm, path) -> None:
    """CPLEX LP: objective (every column listed, in order), rows, bounds, generals, binaries."""
    ex = _Export(std, _lp_name)
    names = ex.cols
    obj = [_term(ex.p[j], names[j], first=(j == 0)) for j in range(len(names))]
    P = sp.coo_array(sp.triu(ex.P))
    if P.nnz:  # 0.5 x'Px = [ sum P_ii x_i^2 + sum_{i<j} 2 P_ij x_i x_j ] / 2
        obj += ["+ ["] + [_term(v if i == j else 2 * v, _qname(names, i, j), first=False)
                          for i, j, v in _sorted_coo(P)] + ["] / 2"]
    if ex.const:
        obj.append(f"{'-' if ex.const < 0 else '+'} {_num(abs(ex.const))}")
    out = ["\\ written by contactmip", "Minimize"] + _wrap(["obj:"] + obj) + ["Subject To"]
    quad = dict(ex.quad_rows)
    A = sp.csr_array(ex.A)
    taken: set[str] = set(ex.row_names)
    for i, (lo, hi) in enumerate(zip(ex.lo, ex.hi)):
        s, e = A.indptr[i], A.indptr[i + 1]
        lhs = [_term(v, names[j], first=(k == 0)) for k, (j, v) in
               enumerate(zip(A.indices[s:e], A.data[s:e]))]
        if i in quad:
            lhs += ["+ ["] + [_term(v if a == b else 2 * v, _qname(names, a, b), first=False)
                              for a, b, v in quad[i] if a <= b]  # Q is symmetric
            lhs.append("]")
        elif not lhs:
            if not names:
                raise ModelError(f"{path}: row {ex.row_names[i]!r} has no terms and the model "
                                 f"no columns; the LP format cannot write it")
            lhs = [f"0 {names[0]}"]
        name = ex.row_names[i]
        if lo == hi:
            parts = [(name, "=", lo)]
        elif np.isfinite(lo) and np.isfinite(hi):
            parts = [(_unique(f"{name}_lo", taken, _lp_name), ">=", lo),
                     (_unique(f"{name}_hi", taken, _lp_name), "<=", hi)]
        else:
            parts = [(name, "<=", hi) if np.isfinite(hi) else (name, ">=", lo)]
        for nm, sense, v in parts:
            out += _wrap([f"{nm}:"] + lhs + [sense, _num(v)])
    out.append("Bounds")
    binary = ex.integer & (ex.lb == 0) & (ex.ub == 1)
    for j, name in enumerate(names):
        lb, ub = ex.lb[j], ex.ub[j]
        if binary[j] or (lb == 0 and ub == np.inf):
            continue
        if lb == -np.inf and ub == np.inf:
            out.append(f" {name} free")
        elif lb == ub:
            out.append(f" {name} = {_num(lb)}")
        elif ub == np.inf:
            out.append(f" {name} >= {_num(lb)}")
        else:
            out.append(f" {'-inf' if lb == -np.inf else _num(lb)} <= {name} <= {_num(ub)}")
    for title, cols in (("Generals", ex.integer & ~binary), ("Binaries", binary)):
        if cols.any():
            out.append(title)
            out += _wrap([names[j] for j in np.flatnonzero(cols)])
    out.append("End")
    _write_text(path, out)


def read_mps(path) -> StandardForm:
    """Read a free MPS file (see the module docstring for the sections and conventions)."""
    b = _Builder(str(path))
    section = None
    obj_row = None
    row_index: dict[str, int] = {}
    free_rows: set[str] = set()
    kinds: list[str] = []
    rhs: list[float] = []
    ranges: dict[int, float] = {}
    integer_marker = False
    marker_ints: set[int] = set()
    bounded: set[int] = set()
    qrow = None
    for lineno, raw in enumerate(_read_text(path), 1):
        line = raw.rstrip()
        if not line.strip() or line.lstrip().startswith("*"):
            continue
        tok = line.split()
        b.line = lineno
        if not line[0].isspace() and not (section == "OBJSENSE" and tok[0].upper() in _SENSES):
            section = tok[0].upper()
            if section not in _MPS_SECTIONS:
                b.fail(f"unsupported MPS section {tok[0]!r}")
            if section == "OBJSENSE" and len(tok) > 1:
                b.sense = _sense(b, tok[1])
            elif section == "QCMATRIX":
                if len(tok) != 2 or tok[1] not in row_index:
                    b.fail("QCMATRIX needs the name of a declared constraint row")
                qrow = row_index[tok[1]]
                if qrow in b.quad:
                    b.fail(f"second QCMATRIX section for row {tok[1]!r}")
                b.quad[qrow] = defaultdict(float)
            elif section == "ENDATA":
                break
            continue
        if section == "OBJSENSE":
            b.sense = _sense(b, tok[0])
        elif section == "ROWS":
            if len(tok) != 2 or tok[0].upper() not in "NELG":
                b.fail("a ROWS line is a type (N, E, L, G) and a name")
            kind, name = tok[0].upper(), tok[1]
            if name in row_index or name in free_rows or name == obj_row:
                b.fail(f"row {name!r} declared twice")
            if kind == "N":
                if obj_row is None:
                    obj_row = name
                else:
                    free_rows.add(name)  # further N rows are ignored, as CPLEX and Gurobi do
                continue
            row_index[name] = len(kinds)
            b.row_names.append(name)
            kinds.append(kind)
            rhs.append(0.0)
        elif section == "COLUMNS":
            if len(tok) >= 3 and tok[1].strip("'\"").upper() == "MARKER":
                mark = tok[2].strip("'\"").upper()
                if mark not in ("INTORG", "INTEND"):
                    b.fail(f"unknown marker {tok[2]!r}")
                integer_marker = mark == "INTORG"
                continue
            if len(tok) not in (3, 5):
                b.fail("a COLUMNS line is a column and one or two (row, value) pairs")
            j = b.col(tok[0], declare=True)
            if integer_marker:
                b.integer[j] = True
                marker_ints.add(j)
            for r, v in zip(tok[1::2], tok[2::2]):
                v = b.coefficient(v)
                if r == obj_row:
                    b.obj[j] += v
                elif r in row_index:
                    b.entries.append((row_index[r], j, v))
                elif r not in free_rows:
                    b.fail(f"column {tok[0]!r} refers to undeclared row {r!r}")
        elif section in ("RHS", "RANGES"):
            pairs = tok[1:] if len(tok) % 2 else tok  # the set name is optional
            if not pairs or len(pairs) % 2:
                b.fail(f"a {section} line is an optional set name and (row, value) pairs")
            for r, v in zip(pairs[::2], pairs[1::2]):
                v = b.num(v)
                i = row_index.get(r)
                if not np.isfinite(v) and (r == obj_row or i is not None) and not (
                        section == "RHS" and i is not None
                        and (kinds[i], v) in (("L", np.inf), ("G", -np.inf))):
                    b.fail(f"{section} of row {r!r} is {v}: it must be finite" + (
                        " (an infinite right-hand side only on the open side of an L or G row)"
                        if section == "RHS" else ""))
                if r == obj_row and section == "RHS":
                    b.offset = -v  # objective constant = -RHS (CPLEX, Gurobi, SCIP, HiGHS)
                elif r in row_index:
                    if section == "RHS":
                        rhs[row_index[r]] = v
                    else:
                        ranges[row_index[r]] = v
                elif r not in free_rows and r != obj_row:
                    b.fail(f"{section} for undeclared row {r!r}")
        elif section == "BOUNDS":
            kind = tok[0].upper()
            if kind not in _BOUND_KINDS:
                b.fail(f"unknown bound type {tok[0]!r}")
            has_value = kind in ("UP", "LO", "FX", "LI", "UI") or (kind == "BV" and len(tok) == 4)
            args = tok[1:]
            if len(args) == (3 if has_value else 2):
                args = args[1:]  # drop the bound set name
            if len(args) != (2 if has_value else 1):
                b.fail(f"bound {kind} expects {'a column and a value' if has_value else 'a column'}")
            j = b.col(args[0])
            v = b.num(args[1]) if has_value else None
            bounded.add(j)
            b.apply_bound(j, kind, v)
        elif section in ("QUADOBJ", "QMATRIX", "QCMATRIX"):
            if len(tok) != 3:
                b.fail(f"a {section} line is two columns and a value")
            i, j, v = b.col(tok[0]), b.col(tok[1]), b.coefficient(tok[2])
            if section == "QCMATRIX":
                b.quad[qrow][i, j] += v
            else:
                b.P[i, j] += v
                if section == "QUADOBJ" and i != j:  # one triangle given: mirror it
                    b.P[j, i] += v
        else:
            b.fail(f"data line outside a section ({section or 'before NAME'})")
    else:
        b.line = None
        b.fail("missing ENDATA")
    if obj_row is None and kinds:
        b.line = None
        b.fail("no objective (N) row")
    for j in marker_ints - bounded:  # MPS: a marker integer without bounds is binary
        b.ub[j] = 1.0
    for i, kind in enumerate(kinds):
        r, v = ranges.get(i), rhs[i]
        lo, hi = {"E": (v, v), "L": (-np.inf, v), "G": (v, np.inf)}[kind]
        if r is not None:
            if kind == "E":
                lo, hi = (v, v + r) if r >= 0 else (v + r, v)
            elif kind == "L":
                lo = v - abs(r)
            else:
                hi = v + abs(r)
        b.lo.append(lo)
        b.hi.append(hi)
    return b.build()


def read_lp(path) -> StandardForm:
    """Read a CPLEX LP file (see the module docstring for what is supported)."""
    b = _Builder(str(path))
    sections: dict[str, list[tuple[str, int]]] = defaultdict(list)
    section = None
    ended = False
    for lineno, raw in enumerate(_read_text(path), 1):
        line = raw.split("\\", 1)[0]
        words = line.split()
        if not words:
            continue
        b.line = lineno
        head, rest = _lp_section(words)
        if head:
            if head == "unsupported":
                b.fail(f"unsupported LP section {words[0]!r}")
            if head in ("min", "max"):
                if "objective" in sections or section == "objective":
                    b.fail("a second objective section (one Minimize or Maximize per file)")
                b.sense = 1.0 if head == "min" else -1.0
                head = "objective"
            section = head
            if section == "end":
                ended = True
                break
            line = " ".join(rest)
        if section is None:
            b.fail("text before the objective section")
        sections[section] += [(t, lineno) for t in _TOKEN.findall(line)]
    if not ended:
        b.line = None
        b.fail("missing End")
    _LPParser(b, sections["objective"]).objective()
    _LPParser(b, sections["constraints"]).constraints()
    _LPParser(b, sections["bounds"]).bounds()
    for title, binary in (("generals", False), ("binaries", True)):
        for t, lineno in sections[title]:
            b.line = lineno
            j = b.col(_lp_checked_name(b, t), declare=True)
            b.integer[j] = True
            if binary:
                b.lb[j], b.ub[j] = max(b.lb[j], 0.0), min(b.ub[j], 1.0)
    return b.build()


# -- writing helpers --------------------------------------------------------------------------
class _Export:
    """Columns (model + cone auxiliaries), rows, quadratic rows and the QP cost of ``std``."""

    def __init__(self, std: StandardForm, legal):
        n = std.n
        ncol = n + sum(c.G.shape[0] for c in std.cones)
        taken: set[str] = set()
        cols = [_unique(std.names(j), taken, legal) for j in range(n)]
        lb, ub, integer = [std.lb], [std.ub], [std.integer]
        blocks = [sp.hstack([std.A, sp.csr_array((std.m, ncol - n))], format="csr")]
        lo, hi = [std.lo], [std.hi]
        rtaken = {"obj"}
        rows = [_unique(_row_label(std, i), rtaken, legal) for i in range(std.m)]
        quad_rows = []
        col = n
        for k, c in enumerate(std.cones):
            r = c.G.shape[0]
            base = c.name or f"cone{k}"
            ys = list(range(col, col + r))
            heads = 1 if c.kind == "soc" else 2
            cols += [_unique(f"{base}_y{i}", taken, legal) for i in range(r)]
            lb.append(np.r_[np.zeros(heads), np.full(r - heads, -np.inf)])
            ub.append(np.full(r, np.inf))
            integer.append(np.zeros(r, dtype=bool))
            # rows G x - y = -h, then the quadratic row (no linear part) sum y_i^2 - ... <= 0
            Y = sp.csr_array((-np.ones(r), (np.arange(r), ys)), shape=(r, ncol))
            blocks += [sp.hstack([c.G, sp.csr_array((r, ncol - n))], format="csr") + Y,
                       sp.csr_array((1, ncol))]
            lo += [-c.h, [-np.inf]]
            hi += [-c.h, [0.0]]
            rows += [_unique(f"{base}_def{i}", rtaken, legal) for i in range(r)]
            rows.append(_unique(base, rtaken, legal))
            Q = [(y, y, 1.0) for y in ys[heads:]]
            Q += [(ys[0], ys[0], -1.0)] if c.kind == "soc" else \
                [(ys[0], ys[1], -0.5), (ys[1], ys[0], -0.5)]
            quad_rows.append((len(rows) - 1, sorted(Q)))
            col += r
        A = sp.csr_array(sp.vstack(blocks, format="csr"))
        lo, hi = np.concatenate(lo).astype(float), np.concatenate(hi).astype(float)
        keep = np.isfinite(lo) | np.isfinite(hi)  # free rows carry nothing
        remap = np.cumsum(keep) - 1
        self.quad_rows = [(int(remap[r]), Q) for r, Q in quad_rows]
        self.A, self.lo, self.hi = sp.csr_array(A[keep]), lo[keep], hi[keep]
        self.row_names = [nm for nm, k in zip(rows, keep) if k]
        self.cols = cols
        self.lb, self.ub = np.concatenate(lb), np.concatenate(ub)
        self.integer = np.concatenate(integer).astype(bool)
        P, p, self.const = std.qp()
        P = sp.csc_array(P)
        P.resize((ncol, ncol))
        self.P = P
        self.p = np.r_[p, np.zeros(ncol - n)]


def _row_label(std: StandardForm, i: int) -> str:
    """``block[k]``: the row's block name and its index inside the block."""
    starts = [st for st, _ in std.row_names if st <= i]
    return f"{std.row_block(i)}[{i - max(starts)}]" if starts else f"row{i}"


def _mps_name(name: str) -> str:
    name = re.sub(r"[^!-~]", "_", name)  # printable ASCII without spaces
    return "_" + name if not name or name[0] in "*$" else name


def _lp_name(name: str) -> str:
    name = re.sub(r"[^A-Za-z0-9!\"#$%&(),.;?@_`'{}|~]", "_",
                  name.replace("[", "(").replace("]", ")"))
    if (not name or not (name[0].isalpha() or name[0] == "_") or name.lower() in _LP_KEYWORDS
            or (name[0] in "eE" and len(name) > 1 and (name[1].isdigit() or name[1] in "eE"))):
        name = "_" + name
    return name


def _unique(name: str, taken: set[str], legal) -> str:
    base = legal(name)
    out, k = base, 1
    while out in taken:
        out, k = f"{base}_{k}", k + 1
    taken.add(out)
    return out


def _mps_bounds(lb, ub, integer):
    """BOUNDS lines (type, value) for one column: lower first, so no default rule applies."""
    if integer and lb == 0 and ub == 1:
        return [("BV", None)]
    if lb == ub:
        return [("FX", lb)]
    if lb == -np.inf and ub == np.inf and not integer:
        return [("FR", None)]
    out = []
    if lb == -np.inf:
        out.append(("MI", None))
    elif lb != 0 or integer:
        out.append(("LI" if integer else "LO", lb))
    if ub != np.inf:
        out.append(("UI" if integer else "UP", ub))
    return out


def _sorted_coo(P):
    order = np.lexsort((P.col, P.row))
    return [(int(P.row[k]), int(P.col[k]), float(P.data[k])) for k in order if P.data[k]]


def _num(v: float) -> str:
    s = repr(float(v) + 0.0)  # + 0.0 turns -0 into 0
    return s[:-2] if s.endswith(".0") else s


def _term(v: float, name: str, first: bool) -> str:
    sign = "-" if v < 0 or (v == 0 and np.signbit(v)) else "+"
    text = f"{_num(abs(v))} {name}"
    return (f"-{text}" if sign == "-" else text) if first else f"{sign} {text}"


def _qname(names, i, j) -> str:
    return f"{names[i]} ^2" if i == j else f"{names[i]} * {names[j]}"


def _wrap(terms: list[str], width: int = 200) -> list[str]:
    lines, cur = [], " "
    for t in terms:
        if len(cur) + len(t) > width and cur.strip():
            lines.append(cur)
            cur = "   "
        cur += " " + t if cur.strip() else t
    lines.append(cur)
    return lines


def _format(path) -> str:
    name = str(path).lower().removesuffix(".gz")
    for fmt in ("mps", "lp"):
        if name.endswith("." + fmt):
            return fmt
    raise ModelError(f"{path}: unknown model file type; use .mps, .lp, .mps.gz or .lp.gz")


def _write_text(path, lines: list[str]) -> None:
    text = "\n".join(lines) + "\n"
    if str(path).endswith(".gz"):
        with gzip.open(path, "wt") as f:
            f.write(text)
    else:
        with open(path, "w") as f:
            f.write(text)


def _read_text(path) -> list[str]:
    try:
        if str(path).endswith(".gz"):
            with gzip.open(path, "rt") as f:
                return f.read().splitlines()
        with open(path) as f:
            return f.read().splitlines()
    except (OSError, EOFError, UnicodeDecodeError, zlib.error) as err:
        raise ModelError(f"{path}: cannot read: {err}") from err


# -- reading helpers --------------------------------------------------------------------------
_MPS_SECTIONS = {"NAME", "OBJSENSE", "ROWS", "COLUMNS", "RHS", "RANGES", "BOUNDS", "QUADOBJ",
                 "QMATRIX", "QCMATRIX", "ENDATA"}
_SENSES = {"MIN": 1.0, "MINIMIZE": 1.0, "MAX": -1.0, "MAXIMIZE": -1.0}
_BOUND_KINDS = {"UP", "LO", "FX", "FR", "MI", "PL", "BV", "LI", "UI"}


def _sense(b, word: str) -> float:
    if word.upper() not in _SENSES:
        b.fail(f"objective sense must be MIN or MAX, not {word!r}")
    return _SENSES[word.upper()]


class _Builder:
    """What a reader collects; :meth:`build` turns it into a StandardForm."""

    def __init__(self, path: str):
        self.path, self.line = path, None
        self.names: list[str] = []
        self.index: dict[str, int] = {}
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.integer: list[bool] = []
        self.lb_line: dict[int, int] = {}  # line of a column's explicit lower bound
        self.ub_line: dict[int, int] = {}
        self.obj: defaultdict[int, float] = defaultdict(float)
        self.P: defaultdict[tuple[int, int], float] = defaultdict(float)  # 0.5 x'Px, full
        self.offset = 0.0
        self.sense = 1.0
        self.entries: list[tuple[int, int, float]] = []
        self.lo: list[float] = []
        self.hi: list[float] = []
        self.row_names: list[str] = []
        self.quad: dict[int, defaultdict] = {}  # row -> x'Qx entries, full

    def fail(self, what: str):
        where = f"{self.path}:{self.line}" if self.line else self.path
        raise ModelError(f"{where}: {what}")

    def num(self, text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            self.fail(f"{text!r} is not a number")
        if np.isnan(v):
            self.fail(f"{text!r} is NaN, not a number")
        return float(np.copysign(np.inf, v)) if abs(v) >= INF_VALUE else v

    def coefficient(self, text: str) -> float:
        v = self.num(text)
        if not np.isfinite(v):
            self.fail(f"coefficient {text!r} is not finite (|value| >= {INF_VALUE:g} is infinite)")
        return v

    def col(self, name: str, declare: bool = False) -> int:
        if name not in self.index:
            if not declare:
                self.fail(f"unknown column {name!r}")
            self.index[name] = len(self.names)
            self.names.append(name)
            self.lb.append(0.0)
            self.ub.append(np.inf)
            self.integer.append(False)
        return self.index[name]

    def apply_bound(self, j: int, kind: str, v) -> None:
        if v is not None and ((kind in ("LO", "LI", "FX") and v == np.inf)
                              or (kind in ("UP", "UI", "FX") and v == -np.inf)):
            self.fail(f"bound {kind} {v} of column {self.names[j]!r} leaves no value")
        if kind in ("LI", "UI", "BV"):
            self.integer[j] = True
        if kind in ("LO", "LI", "FX", "MI", "FR", "BV"):
            self.lb[j] = {"MI": -np.inf, "FR": -np.inf, "BV": 0.0}.get(kind, v)
            self.lb_line[j] = self.line
        if kind in ("UP", "UI", "FX", "PL", "FR", "BV"):
            self.ub[j] = {"PL": np.inf, "FR": np.inf, "BV": 1.0}.get(kind, v)
            self.ub_line[j] = self.line

    def row(self, name: str, lin: dict, quad: dict, lo: float, hi: float) -> None:
        i = len(self.lo)
        self.row_names.append(name)
        self.entries += [(i, j, v) for j, v in lin.items()]
        self.lo.append(lo)
        self.hi.append(hi)
        if quad:
            self.quad[i] = quad

    def build(self) -> StandardForm:
        self.line = None
        n, m = len(self.names), len(self.lo)
        lb, ub = np.array(self.lb, dtype=float), np.array(self.ub, dtype=float)
        for j in np.flatnonzero(lb > ub):
            default = "" if j in self.lb_line else (
                " (the default lower bound 0; CPLEX/Gurobi would make it -inf, SCIP/HiGHS keep 0:"
                " give the lower bound explicitly)")
            self.line = self.ub_line.get(j, self.lb_line.get(j))
            self.fail(f"column {self.names[j]!r}: lower bound {lb[j]}{default} above upper "
                      f"bound {ub[j]}")
        rows, cols, vals = zip(*self.entries) if self.entries else ((), (), ())
        A = sp.csr_array((vals, (rows, cols)), shape=(m, n))
        A.sum_duplicates()
        lo, hi = np.array(self.lo, dtype=float), np.array(self.hi, dtype=float)
        cones = []
        for i in sorted(self.quad):
            cones.append(self._cone(i, A, lo[i], hi[i], lb))
        keep = np.setdiff1d(np.arange(m), list(self.quad))
        q = np.zeros(n)
        for j, v in self.obj.items():
            q[j] += v
        F, w = _squares(self.P, n, self.sense, self.path)
        names = VarNames([(j, nm, ()) for j, nm in enumerate(self.names)])
        row_names = [(k, self.row_names[i]) for k, i in enumerate(keep)]
        return StandardForm(lb, ub, np.array(self.integer, dtype=bool), sp.csr_array(A[keep]),
                            lo[keep], hi[keep], cones, F, np.zeros(F.shape[0]), w,
                            self.sense * q, self.sense * self.offset, names,
                            row_names=row_names)

    def _cone(self, i, A, lo, hi, lb) -> Cone:
        """The cone of quadratic row ``i``: x'Qx + a'x in [lo, hi], one side infinite."""
        name = self.row_names[i]
        if np.isfinite(lo) == np.isfinite(hi):
            self.fail(f"quadratic row {name!r} must be one-sided (<= or >=); equality or "
                      f"ranged quadratic rows are not convex")
        s = 1.0 if np.isfinite(hi) else -1.0  # s (x'Qx + a'x) <= s * side
        b = s * (hi if s > 0 else lo)
        a = s * A[[i]].toarray().ravel()
        sym: defaultdict[tuple[int, int], float] = defaultdict(float)
        for (r, c), v in self.quad[i].items():
            sym[min(r, c), max(r, c)] += s * v * (1.0 if r == c else 0.5)
        sym = {k: v for k, v in sym.items() if v}
        diag = {r: v for (r, c), v in sym.items() if r == c}
        off = {k: v for k, v in sym.items() if k[0] != k[1]}
        n = lb.size

        def unit(coef, j):
            return sp.csr_array(([coef], ([0], [j])), shape=(1, n))
        if not a.any() and b == 0:
            neg = [j for j, v in diag.items() if v < 0]
            if not off and len(neg) == 1 and lb[neg[0]] >= 0:
                t = neg[0]
                rest = [unit(np.sqrt(v), j) for j, v in diag.items() if j != t]
                G = sp.vstack([unit(np.sqrt(-diag[t]), t)] + rest, format="csr")
                return Cone("soc", G, np.zeros(G.shape[0]), name)
            if len(off) == 1 and not neg:
                (u, v), c = next(iter(off.items()))
                if c < 0 and u not in diag and v not in diag and lb[u] >= 0 and lb[v] >= 0:
                    rest = [unit(np.sqrt(d), j) for j, d in diag.items()]
                    G = sp.vstack([unit(-2.0 * c, u), unit(1.0, v)] + rest, format="csr")
                    return Cone("rsoc", G, np.zeros(G.shape[0]), name)
        cols = sorted({j for k in sym for j in k})
        pos = {j: k for k, j in enumerate(cols)}
        Q = np.zeros((len(cols), len(cols)))
        for (r, c), v in sym.items():
            Q[pos[r], pos[c]] = Q[pos[c], pos[r]] = v
        try:
            R, w = psd_squares(Q)
        except NotConvex as err:
            self.fail(f"quadratic row {name!r} is neither a second-order cone pattern nor "
                      f"convex (eigenvalue {err.eigenvalue:.3g})")
        R = np.sqrt(w)[:, None] * R  # x'Qx = ||R x_cols||^2
        rr, cc = np.nonzero(R)
        rest = sp.csr_array((R[rr, cc], (rr, np.array(cols)[cc])), shape=(R.shape[0], n))
        G = sp.vstack([sp.csr_array(-a[None, :]), sp.csr_array((1, n)), rest], format="csr")
        h = np.r_[b, 1.0, np.zeros(R.shape[0])]
        return Cone("rsoc", G, h, name)


def _squares(Pd: dict, n: int, sense: float, path: str):
    """Factor the Hessian (0.5 x'Px, full entries) into rows F and weights w: sum w (F x)^2."""
    Pd = {k: v for k, v in Pd.items() if v}
    if not Pd:
        return sp.csr_array((0, n)), np.zeros(0)
    r, c = (np.array(a) for a in zip(*Pd))
    P = sp.coo_array((np.array(list(Pd.values())) * sense, (r, c)), shape=(n, n)).tocsr()
    P = 0.5 * (P + P.T)
    _, label = connected_components(P, directed=False)
    rows, weights = [], []
    used = np.zeros(n, dtype=bool)
    used[r] = used[c] = True
    for k in np.unique(label[used]):
        cols = np.flatnonzero(label == k)
        try:
            R, w = psd_squares(P[cols][:, cols].toarray())
        except NotConvex as err:
            raise ModelError(f"{path}: the quadratic objective is not convex (eigenvalue "
                             f"{err.eigenvalue:.3g} on a block of {cols.size} columns starting at "
                             f"column {cols[0]})") from None
        for lk, vk in zip(w, R):
            rows.append(sp.csr_array((vk, (np.zeros(cols.size, dtype=int), cols)), shape=(1, n)))
            weights.append(0.5 * lk)
    F = sp.vstack(rows, format="csr") if rows else sp.csr_array((0, n))
    return sp.csr_array(F), np.array(weights)


# -- LP parsing -------------------------------------------------------------------------------
_TOKEN = re.compile(r"<=|>=|=<|=>|[<>=+\-*/^\[\]:]"
                    r"|(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![^\s<>=+\-*/^\[\]:])"
                    r"|[^\s<>=+\-*/^\[\]:]+")
_NUMBER = re.compile(r"(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|(?i:inf|infinity)")
_OPS = {"<=": "<=", "=<": "<=", "<": "<=", ">=": ">=", "=>": ">=", ">": ">=", "=": "="}
_LP_HEADS = {"min": "min", "minimize": "min", "minimum": "min", "max": "max",
             "maximize": "max", "maximum": "max", "st": "constraints", "s.t.": "constraints",
             "bounds": "bounds", "bound": "bounds", "generals": "generals",
             "general": "generals", "gen": "generals", "integers": "generals",
             "binaries": "binaries", "binary": "binaries", "bin": "binaries", "end": "end",
             "semi-continuous": "unsupported", "semis": "unsupported", "semi": "unsupported",
             "sos": "unsupported"}


def _lp_section(words: list[str]):
    """(section, rest of the line) when the line opens a section, else (None, words)."""
    if " ".join(words[:2]).lower() in ("subject to", "such that"):
        return "constraints", words[2:]
    head = _LP_HEADS.get(words[0].lower())
    return (head, words[1:]) if head else (None, words)


def _lp_checked_name(b: _Builder, tok: str, what: str = "variable") -> str:
    """``tok`` if it can name a variable or a row in the LP format (CPLEX's rules: not a
    number, an operator or a keyword, and not starting with a digit or a period)."""
    if tok in _OPS or tok in "+-*/^[]:" or _NUMBER.fullmatch(tok):
        b.fail(f"expected a {what} name, found {tok!r}")
    if tok[0].isdigit() or tok[0] == ".":
        b.fail(f"{tok!r} is not a name (a name cannot start with a digit or a period; "
               f"write '{tok[0]} {tok[1:]}' for a product)")
    if tok.lower() in ("nan", "inf", "infinity"):
        b.fail(f"{tok!r} is neither a finite number nor a {what} name")
    if tok.lower() in _LP_KEYWORDS:
        b.fail(f"{tok!r} is a keyword of the LP format, not a {what} name")
    return tok


class _LPParser:
    """Recursive-descent reader of one LP section's tokens into a :class:`_Builder`.

    Strict where SCIP's reader is: terms are joined by ``+`` or ``-``, coefficients are finite
    numbers, names are not numbers or keywords (``nan``, ``inf``), and a row or bound ends at its
    number (what follows on the same line must be a new row's label)."""

    def __init__(self, b: _Builder, tokens: list[tuple[str, int]]):
        self.b, self.t, self.k = b, tokens, 0

    def peek(self, d: int = 0):
        k = self.k + d
        return self.t[k][0] if k < len(self.t) else None

    def next(self) -> str:
        if self.k >= len(self.t):
            self.b.fail("unexpected end of section")
        tok, self.b.line = self.t[self.k]
        self.k += 1
        return tok

    def fail_here(self, what: str):
        """Fail at the line of the next token."""
        if self.k < len(self.t):
            self.b.line = self.t[self.k][1]
        self.b.fail(what)

    def signs(self) -> tuple[float, int]:
        """The product of the leading ``+`` / ``-`` tokens, and how many there were."""
        sign, count = 1.0, 0
        while self.peek() in ("+", "-"):
            sign *= -1.0 if self.next() == "-" else 1.0
            count += 1
        return sign, count

    def is_value(self, d: int = 0) -> bool:
        """Whether a (signed) number starts ``d`` tokens ahead."""
        while self.peek(d) in ("+", "-"):
            d += 1
        tok = self.peek(d)
        return tok is not None and bool(_NUMBER.fullmatch(tok))

    def value(self) -> float:
        sign, _ = self.signs()
        tok = self.next()
        if tok.lower() in ("inf", "infinity"):
            return sign * np.inf
        if not _NUMBER.fullmatch(tok):
            self.b.fail(f"expected a number, found {tok!r}")
        return sign * self.b.num(tok)

    def coefficient(self) -> float:
        v = self.value()
        if not np.isfinite(v):
            self.b.fail(f"coefficient {self.t[self.k - 1][0]!r} is not finite (|value| >= "
                        f"{INF_VALUE:g} is infinite)")
        return v

    def name(self) -> int:
        return self.b.col(_lp_checked_name(self.b, self.next()), declare=True)

    def label(self) -> str | None:
        if self.peek(1) == ":":
            tok = _lp_checked_name(self.b, self.next(), "row")
            self.next()
            return tok
        return None

    def end_of_line(self, what: str) -> None:
        """What follows ``what`` on its line must start a new labelled row."""
        line = self.b.line
        if self.k < len(self.t) and self.t[self.k][1] == line and self.peek(1) != ":":
            self.fail_here(f"{what}: unexpected {self.peek()!r} after its number (a right-hand "
                           f"side or bound is one number; terms are joined by + or -)")

    def expr(self):
        """Linear terms, quadratic terms (x'Mx, M full) and constant, up to a sense or the end."""
        lin, quad, const = defaultdict(float), defaultdict(float), 0.0
        first = True
        while self.peek() is not None and self.peek() not in _OPS:
            if not first and self.peek() not in ("+", "-"):
                self.fail_here(f"expected + or - before {self.peek()!r} (terms are joined by "
                               f"+ or -)")
            first = False
            sign, _ = self.signs()
            if self.peek() == "[":
                self.next()
                self.bracket(quad, sign)
            elif self.is_value():
                c = sign * self.coefficient()
                nxt = self.peek()
                if nxt is None or nxt in _OPS or nxt in "+-[":
                    const += c
                else:
                    lin[self.name()] += c
            else:
                lin[self.name()] += sign
        return lin, quad, const

    def bracket(self, quad, sign: float) -> None:
        terms = []
        while self.peek() != "]":
            if terms and self.peek() not in ("+", "-"):
                self.fail_here(f"expected + or - before {self.peek()!r} in a quadratic term")
            s, _ = self.signs()
            c = s * (self.coefficient() if self.is_value() else 1.0)
            a = self.name()
            op = self.next()
            if op == "^":
                if self.value() != 2:
                    self.b.fail("only squares (^2) are allowed in quadratic terms")
                terms.append((a, a, c))
            elif op == "*":
                terms.append((a, self.name(), c))
            else:
                self.b.fail(f"a quadratic term is 'x ^2' or 'x * y', found {op!r}")
        self.next()
        div = 1.0
        if self.peek() == "/":
            self.next()
            div = self.value()
            if not (np.isfinite(div) and div > 0):
                self.b.fail(f"a quadratic term is divided by a positive number, not {div}")
        for a, bcol, c in terms:
            v = sign * c / div
            if a == bcol:
                quad[a, a] += v
            else:
                quad[a, bcol] += v / 2
                quad[bcol, a] += v / 2

    def objective(self) -> None:
        self.label()
        lin, quad, const = self.expr()
        if self.peek() is not None:
            self.next()
            self.b.fail("a comparison in the objective")
        for j, v in lin.items():
            self.b.obj[j] += v
        for k, v in quad.items():  # [ x'Mx ] = 0.5 x'Px  =>  P = 2 M
            self.b.P[k] += 2 * v
        self.b.offset += const

    def constraints(self) -> None:
        labels: set[str] = set()
        while self.peek() is not None:
            label = self.label()
            if label in labels:
                self.b.fail(f"row {label!r} is defined twice")
            if label is not None:
                labels.add(label)
            name = label or f"R{len(self.b.lo)}"
            if self.is_value() and self.peek(self._sign_len() + 1) in _OPS:
                left = self.value()
                op1 = _OPS[self.next()]
                lin, quad, const = self.expr()
                op2 = _OPS[self.next()] if self.peek() else None
                right = self.value() if op2 else None
                if op1 != op2 or op1 == "=":
                    self.b.fail(f"row {name!r}: a ranged row is 'lo <= expr <= hi'")
                lo, hi = (left, right) if op1 == "<=" else (right, left)
            else:
                lin, quad, const = self.expr()
                if self.peek() is None:
                    self.b.fail(f"row {name!r} has no sense (<=, >=, =)")
                if not (lin or quad):
                    self.fail_here(f"row {name!r} has no terms before its sense")
                op = _OPS[self.next()]
                rhs = self.value()
                lo = rhs if op in (">=", "=") else -np.inf
                hi = rhs if op in ("<=", "=") else np.inf
            if lo == np.inf or hi == -np.inf or lo > hi:
                self.b.fail(f"row {name!r}: no value satisfies {lo} <= row <= {hi}")
            self.end_of_line(f"row {name!r}")
            self.b.row(name, dict(lin), dict(quad), lo - const, hi - const)

    def _sign_len(self) -> int:
        d = 0
        while self.peek(d) in ("+", "-"):
            d += 1
        return d

    def bounds(self) -> None:
        while self.peek() is not None:
            if self.is_value():
                v = self.value()
                op = _OPS.get(self.next())
                j = self.name()
                self._bound(j, {"<=": ">=", ">=": "<=", "=": "="}.get(op), v)
                if self.peek() in _OPS:
                    op = _OPS[self.next()]
                    self._bound(j, op, self.value())
            else:
                j = self.name()
                if (self.peek() or "").lower() == "free":
                    self.next()
                    self._bound(j, ">=", -np.inf)
                    self._bound(j, "<=", np.inf)
                else:
                    self._bound(j, _OPS.get(self.next()), self.value())
            self.end_of_line(f"bound of {self.b.names[j]!r}")

    def _bound(self, j: int, op, v: float) -> None:
        if op is None:
            self.b.fail("a bound is 'x <= v', 'x >= v', 'x = v', 'lo <= x <= hi' or 'x free'")
        if (op in (">=", "=") and v == np.inf) or (op in ("<=", "=") and v == -np.inf):
            self.b.fail(f"bound {op} {v} of {self.b.names[j]!r} leaves no value")
        if op in (">=", "="):
            self.b.lb[j] = v
            self.b.lb_line[j] = self.b.line
        if op in ("<=", "="):
            self.b.ub[j] = v
            self.b.ub_line[j] = self.b.line
