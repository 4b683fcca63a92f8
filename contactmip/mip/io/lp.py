"""CPLEX LP: objective (every column listed, in order), rows, bounds, generals, binaries.

The objective constant is a trailing constant term (CPLEX, SCIP, HiGHS; Gurobi 14 reads it as a
variable); a ranged row is two rows (``_lo``, ``_hi``), since SCIP rejects ``lo <= expr <= hi``;
rows free on both sides are dropped. The reader is strict where SCIP's is (see
:class:`_LPParser`): an error names ``file:line``.
"""
from __future__ import annotations

import re
from collections import defaultdict

import numpy as np
import scipy.sparse as sp

from ..errors import ModelError
from ..standard import StandardForm
from .common import INF_VALUE, Builder, Export, num, read_text, sorted_coo, unique, write_text

_LP_KEYWORDS = {"st", "s.t.", "subject", "such", "bounds", "bound", "min", "max", "minimize",
                "maximize", "minimum", "maximum", "binary", "binaries", "bin", "general",
                "generals", "gen", "integer", "integers", "end", "free", "inf", "infinity",
                "nan", "semi", "semis", "semi-continuous", "sos"}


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


def write_lp(std: StandardForm, path) -> None:
    """CPLEX LP: objective (every column listed, in order), rows, bounds, generals, binaries."""
    ex = Export(std, _lp_name)
    names = ex.cols
    obj = [_term(ex.p[j], names[j], first=(j == 0)) for j in range(len(names))]
    P = sp.coo_array(sp.triu(ex.P))
    if P.nnz:  # 0.5 x'Px = [ sum P_ii x_i^2 + sum_{i<j} 2 P_ij x_i x_j ] / 2
        obj += ["+ ["] + [_term(v if i == j else 2 * v, _qname(names, i, j), first=False)
                          for i, j, v in sorted_coo(P)] + ["] / 2"]
    if ex.const:
        obj.append(f"{'-' if ex.const < 0 else '+'} {num(abs(ex.const))}")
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
            parts = [(unique(f"{name}_lo", taken, _lp_name), ">=", lo),
                     (unique(f"{name}_hi", taken, _lp_name), "<=", hi)]
        else:
            parts = [(name, "<=", hi) if np.isfinite(hi) else (name, ">=", lo)]
        for nm, sense, v in parts:
            out += _wrap([f"{nm}:"] + lhs + [sense, num(v)])
    out.append("Bounds")
    binary = ex.integer & (ex.lb == 0) & (ex.ub == 1)
    for j, name in enumerate(names):
        lb, ub = ex.lb[j], ex.ub[j]
        if binary[j] or (lb == 0 and ub == np.inf):
            continue
        if lb == -np.inf and ub == np.inf:
            out.append(f" {name} free")
        elif lb == ub:
            out.append(f" {name} = {num(lb)}")
        elif ub == np.inf:
            out.append(f" {name} >= {num(lb)}")
        else:
            out.append(f" {'-inf' if lb == -np.inf else num(lb)} <= {name} <= {num(ub)}")
    for title, cols in (("Generals", ex.integer & ~binary), ("Binaries", binary)):
        if cols.any():
            out.append(title)
            out += _wrap([names[j] for j in np.flatnonzero(cols)])
    out.append("End")
    write_text(path, out)


def read_lp(path) -> StandardForm:
    """Read a CPLEX LP file (see the module docstring for what is supported)."""
    b = Builder(str(path))
    sections: dict[str, list[tuple[str, int]]] = defaultdict(list)
    section = None
    ended = False
    for lineno, raw in enumerate(read_text(path), 1):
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


def _lp_name(name: str) -> str:
    name = re.sub(r"[^A-Za-z0-9!\"#$%&(),.;?@_`'{}|~]", "_",
                  name.replace("[", "(").replace("]", ")"))
    if (not name or not (name[0].isalpha() or name[0] == "_") or name.lower() in _LP_KEYWORDS
            or (name[0] in "eE" and len(name) > 1 and (name[1].isdigit() or name[1] in "eE"))):
        name = "_" + name
    return name


def _term(v: float, name: str, first: bool) -> str:
    sign = "-" if v < 0 or (v == 0 and np.signbit(v)) else "+"
    text = f"{num(abs(v))} {name}"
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


def _lp_section(words: list[str]):
    """(section, rest of the line) when the line opens a section, else (None, words)."""
    if " ".join(words[:2]).lower() in ("subject to", "such that"):
        return "constraints", words[2:]
    head = _LP_HEADS.get(words[0].lower())
    return (head, words[1:]) if head else (None, words)


def _lp_checked_name(b: Builder, tok: str, what: str = "variable") -> str:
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
    """Recursive-descent reader of one LP section's tokens into a :class:`Builder`.

    Strict where SCIP's reader is: terms are joined by ``+`` or ``-``, coefficients are finite
    numbers, names are not numbers or keywords (``nan``, ``inf``), and a row or bound ends at its
    number (what follows on the same line must be a new row's label)."""

    def __init__(self, b: Builder, tokens: list[tuple[str, int]]):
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
