"""What the MPS and LP readers and writers share: the export of a StandardForm (cones as
auxiliary columns ``y = G x + h`` with one quadratic row ``sum y_i^2 - y_0^2 <= 0``, SOC, or
``sum y_i^2 - y_0 y_1 <= 0``, rotated, as Gurobi and CPLEX write cones; the cost as
``0.5 x'Px + p.x + const``), the strict builder both readers fill (quadratic rows become cones:
SOC pattern, rotated pattern, or convex ``x'Qx + a'x <= b`` as a rotated cone with second
factor 1; the Hessian factored per connected block into weighted squares; a maximisation read
as minimising the negated cost), number formatting and (gzipped) text files.
"""
from __future__ import annotations

import gzip
import zlib
from collections import defaultdict

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..adapters import NotConvex, psd_squares
from ..errors import ModelError
from ..standard import Cone, StandardForm, VarNames

INF_VALUE = 1e30  # |value| >= this is infinite on read


class Export:
    """Columns (model + cone auxiliaries), rows, quadratic rows and the QP cost of ``std``."""

    def __init__(self, std: StandardForm, legal):
        n = std.n
        ncol = n + sum(c.G.shape[0] for c in std.cones)
        taken: set[str] = set()
        cols = [unique(std.names(j), taken, legal) for j in range(n)]
        lb, ub, integer = [std.lb], [std.ub], [std.integer]
        blocks = [sp.hstack([std.A, sp.csr_array((std.m, ncol - n))], format="csr")]
        lo, hi = [std.lo], [std.hi]
        rtaken = {"obj"}
        rows = [unique(row_label(std, i), rtaken, legal) for i in range(std.m)]
        quad_rows = []
        col = n
        for k, c in enumerate(std.cones):
            r = c.G.shape[0]
            base = c.name or f"cone{k}"
            ys = list(range(col, col + r))
            heads = 1 if c.kind == "soc" else 2
            cols += [unique(f"{base}_y{i}", taken, legal) for i in range(r)]
            lb.append(np.r_[np.zeros(heads), np.full(r - heads, -np.inf)])
            ub.append(np.full(r, np.inf))
            integer.append(np.zeros(r, dtype=bool))
            # rows G x - y = -h, then the quadratic row (no linear part) sum y_i^2 - ... <= 0
            Y = sp.csr_array((-np.ones(r), (np.arange(r), ys)), shape=(r, ncol))
            blocks += [sp.hstack([c.G, sp.csr_array((r, ncol - n))], format="csr") + Y,
                       sp.csr_array((1, ncol))]
            lo += [-c.h, [-np.inf]]
            hi += [-c.h, [0.0]]
            rows += [unique(f"{base}_def{i}", rtaken, legal) for i in range(r)]
            rows.append(unique(base, rtaken, legal))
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


def row_label(std: StandardForm, i: int) -> str:
    """``block[k]``: the row's block name and its index inside the block."""
    starts = [st for st, _ in std.row_names if st <= i]
    return f"{std.row_block(i)}[{i - max(starts)}]" if starts else f"row{i}"


def unique(name: str, taken: set[str], legal) -> str:
    base = legal(name)
    out, k = base, 1
    while out in taken:
        out, k = f"{base}_{k}", k + 1
    taken.add(out)
    return out


def sorted_coo(P):
    order = np.lexsort((P.col, P.row))
    return [(int(P.row[k]), int(P.col[k]), float(P.data[k])) for k in order if P.data[k]]


def num(v: float) -> str:
    s = repr(float(v) + 0.0)  # + 0.0 turns -0 into 0
    return s[:-2] if s.endswith(".0") else s


def model_format(path) -> str:
    name = str(path).lower().removesuffix(".gz")
    for fmt in ("mps", "lp"):
        if name.endswith("." + fmt):
            return fmt
    raise ModelError(f"{path}: unknown model file type; use .mps, .lp, .mps.gz or .lp.gz")


def write_text(path, lines: list[str]) -> None:
    text = "\n".join(lines) + "\n"
    if str(path).endswith(".gz"):
        with gzip.open(path, "wt") as f:
            f.write(text)
    else:
        with open(path, "w") as f:
            f.write(text)


def read_text(path) -> list[str]:
    try:
        if str(path).endswith(".gz"):
            with gzip.open(path, "rt") as f:
                return f.read().splitlines()
        with open(path) as f:
            return f.read().splitlines()
    except (OSError, EOFError, UnicodeDecodeError, zlib.error) as err:
        raise ModelError(f"{path}: cannot read: {err}") from err


class Builder:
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
        F, w = squares(self.P, n, self.sense, self.path)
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


def squares(Pd: dict, n: int, sense: float, path: str):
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
