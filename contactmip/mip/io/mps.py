"""Free MPS: markers, RANGES, BOUNDS, QUADOBJ (upper triangle) and QCMATRIX (full).

The objective constant is ``-RHS`` of the objective row (CPLEX, Gurobi, SCIP and HiGHS agree);
ranged rows are RANGES; integer columns always get an explicit lower bound, so the rule "a
marker integer without bounds is binary" (which SCIP, HiGHS and Gurobi all apply) never matters
for our files. The reader is strict: an error names ``file:line``.
"""
from __future__ import annotations

import re
from collections import defaultdict

import numpy as np
import scipy.sparse as sp

from ..standard import StandardForm
from .common import Builder, Export, num, read_text, sorted_coo, write_text

_MPS_SECTIONS = {"NAME", "OBJSENSE", "ROWS", "COLUMNS", "RHS", "RANGES", "BOUNDS", "QUADOBJ",
                 "QMATRIX", "QCMATRIX", "ENDATA"}


_SENSES = {"MIN": 1.0, "MINIMIZE": 1.0, "MAX": -1.0, "MAXIMIZE": -1.0}


_BOUND_KINDS = {"UP", "LO", "FX", "FR", "MI", "PL", "BV", "LI", "UI"}


def write_mps(std: StandardForm, path) -> None:
    """Free MPS with markers, RANGES, BOUNDS, QUADOBJ (upper triangle) and QCMATRIX (full)."""
    ex = Export(std, _mps_name)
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
        out += [f"    {name}  {r}  {num(v)}" for r, v in entries]
    if in_int:
        out.append("    MARKER  'MARKER'  'INTEND'")
    out.append("RHS")
    if ex.const:
        out.append(f"    RHS  obj  {num(-ex.const)}")
    out += [f"    RHS  {rows[i]}  {num(v)}" for i, v in enumerate(rhs) if v]
    if ranges:
        out.append("RANGES")
        out += [f"    RNG  {rows[i]}  {num(r)}" for i, r in ranges]
    out.append("BOUNDS")
    for j, name in enumerate(names):
        out += [f" {kind} BND  {name}" + (f"  {num(v)}" if v is not None else "")
                for kind, v in _mps_bounds(ex.lb[j], ex.ub[j], ex.integer[j])]
    P = sp.coo_array(sp.triu(ex.P))
    if P.nnz:
        out.append("QUADOBJ")
        out += [f"    {names[i]}  {names[j]}  {num(v)}" for i, j, v in sorted_coo(P)]
    for r, Q in ex.quad_rows:
        out.append(f"QCMATRIX  {rows[r]}")
        out += [f"    {names[i]}  {names[j]}  {num(v)}" for i, j, v in Q]
    out.append("ENDATA")
    write_text(path, out)


def read_mps(path) -> StandardForm:
    """Read a free MPS file (see the module docstring for the sections and conventions)."""
    b = Builder(str(path))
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
    for lineno, raw in enumerate(read_text(path), 1):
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


def _sense(b, word: str) -> float:
    if word.upper() not in _SENSES:
        b.fail(f"objective sense must be MIN or MAX, not {word!r}")
    return _SENSES[word.upper()]


def _mps_name(name: str) -> str:
    name = re.sub(r"[^!-~]", "_", name)  # printable ASCII without spaces
    return "_" + name if not name or name[0] in "*$" else name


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
