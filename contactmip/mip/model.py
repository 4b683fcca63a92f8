"""The mixed-integer model every planner builds: variables (continuous, binary, integer) with
bounds, linear rows, second-order and rotated cones, a convex quadratic cost held as a weighted
sum of squares of affine terms plus a linear part and a constant, and logical constraints
(``implies``, ``complementarity``, thesis eq. 5.5) kept symbolic until :meth:`Model.compile`
writes them as big-M rows (:mod:`.bigm`) after optional bound tightening (:mod:`.tighten`).
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from .adapters import psd_squares
from .bigm import BigMReport, Implication, bigm_rows, interval_M
from .errors import ModelError
from .expr import Affine, Constraint, Var, as_affine, describe, vstack
from .standard import Cone, StandardForm, VarNames
from .probing import probe
from .tighten import InfeasibleBounds, tighten_bounds

TIGHTEN = ("none", "propagate", "lp", "probe")  # compile's bound tightenings

KINDS = {"continuous": 0, "binary": 1, "integer": 2}


class Model:
    """A mixed-integer convex model built with vectorised expressions.

    >>> m = Model()
    >>> x = m.add_vars(3, lb=-1, ub=1)
    >>> z = m.add_vars(3, kind="binary")
    >>> m.add(x.sum() >= 0.5)
    >>> m.implies(z, x <= 0)            # z_i = 1 => x_i <= 0, M from the bounds of x
    >>> m.add_cost_squares(x - 0.3)     # sum (x_i - 0.3)^2
    """

    def __init__(self, name: str = "model", problem_class: str = "generic"):
        self.name = name
        self.problem_class = problem_class
        self._lb: list[np.ndarray] = []
        self._ub: list[np.ndarray] = []
        self._kind: list[np.ndarray] = []
        self._blocks: list[tuple[int, str, tuple[int, ...]]] = []
        self.n = 0
        self._rows: list[tuple[Affine, np.ndarray, np.ndarray, str]] = []
        self._cones: list[tuple[str, Affine, str]] = []
        self._implications: list[Implication] = []
        self._squares: list[tuple[Affine, np.ndarray]] = []
        self._linear: list[Affine] = []
        self._const = 0.0

    # -- variables ------------------------------------------------------------------------
    def add_vars(self, shape=(), lb=-np.inf, ub=np.inf, kind: str = "continuous",
                 name: str = "x") -> Var:
        """A block of variables; ``kind`` is continuous, binary or integer; ``shape`` an int or a
        tuple of ints >= 0; bounds broadcast to the shape, lb < +inf and ub > -inf."""
        if kind not in KINDS:
            raise ModelError(f"unknown variable kind {kind!r}; use one of {sorted(KINDS)}")
        shape = _shape(shape, name)
        size = int(np.prod(shape)) if shape else 1
        try:
            lb = np.broadcast_to(np.asarray(lb, dtype=float), shape).reshape(-1).copy()
            ub = np.broadcast_to(np.asarray(ub, dtype=float), shape).reshape(-1).copy()
        except (ValueError, TypeError):
            raise ModelError(f"variable block {name!r}: bounds of shape {np.shape(lb)} and "
                             f"{np.shape(ub)} do not fit the shape {shape}") from None
        if kind == "binary":
            lb, ub = np.maximum(lb, 0.0), np.minimum(ub, 1.0)
        if np.isnan(lb).any() or np.isnan(ub).any():
            raise ModelError(f"variable block {name!r}: NaN bound")
        if (lb == np.inf).any() or (ub == -np.inf).any():
            raise ModelError(f"variable block {name!r}: a lower bound of +inf or an upper bound "
                             f"of -inf leaves no value")
        if (lb > ub).any():
            j = int(np.argmax(lb > ub))
            raise ModelError(f"variable block {name!r}: lower bound {lb[j]} > upper bound {ub[j]} at entry {j}")
        idx = np.arange(self.n, self.n + size).reshape(shape)
        self._blocks.append((self.n, name, shape))
        self._lb.append(lb)
        self._ub.append(ub)
        self._kind.append(np.full(size, KINDS[kind], dtype=np.int8))
        self.n += size
        return Var(idx, name, self)

    @property
    def lb(self) -> np.ndarray:
        return np.concatenate(self._lb) if self._lb else np.zeros(0)

    @property
    def ub(self) -> np.ndarray:
        return np.concatenate(self._ub) if self._ub else np.zeros(0)

    @property
    def kind(self) -> np.ndarray:
        return np.concatenate(self._kind) if self._kind else np.zeros(0, dtype=np.int8)

    def var_name(self, j: int) -> str:
        return VarNames(self._blocks)(j)

    def set_bounds(self, var: Var, lb=None, ub=None) -> None:
        """Change bounds of existing variables (e.g. to fix binaries or update a state)."""
        self._check_vars(var, "set_bounds")
        lbs, ubs = self.lb, self.ub
        idx = var.idx.reshape(-1)
        for value, target in ((lb, lbs), (ub, ubs)):
            if value is not None:
                try:
                    v = np.broadcast_to(np.asarray(value, dtype=float), var.shape).reshape(-1)
                except ValueError:
                    raise ModelError(f"bounds of {var.name}: shape {np.shape(value)} does not "
                                     f"fit {var.shape}") from None
                if np.isnan(v).any():
                    raise ModelError(f"bounds of {var.name}: NaN value")
                if (v == (np.inf if target is lbs else -np.inf)).any():
                    raise ModelError(f"bounds of {var.name}: a lower bound of +inf or an upper "
                                     f"bound of -inf leaves no value")
                target[idx] = v
        if (lbs[idx] > ubs[idx]).any():
            raise ModelError(f"bounds of {var.name}: lower bound above upper bound")
        self._lb, self._ub = [lbs], [ubs]

    # -- constraints ----------------------------------------------------------------------
    def add(self, constraint: Constraint, name: str = "c") -> None:
        """Add linear rows ``lo <= expr <= hi`` (from ``expr <= ...``, ``>=``, ``==``)."""
        if not isinstance(constraint, Constraint):
            raise ModelError(f"Model.add takes a Constraint (from <=, >=, ==), got {type(constraint).__name__}")
        self._check_width(constraint.expr, name)
        self._rows.append((constraint.expr, constraint.lo, constraint.hi, name))

    def add_nonnegative(self, expr, name: str = "nonneg") -> None:
        """``expr >= 0``; rows on a single variable become bounds instead of rows."""
        e = as_affine(expr)
        self._check_width(e, name)
        A = sp.csr_array(e.A)
        single = np.diff(A.indptr) == 1
        if single.any():
            rows = np.flatnonzero(single)
            cols, a = A.indices[A.indptr[rows]], A.data[A.indptr[rows]]
            bound = -e.c[rows] / a  # a x + c >= 0  <=>  x >= -c/a (a > 0), x <= -c/a (a < 0)
            lbs, ubs = self.lb, self.ub
            np.maximum.at(lbs, cols[a > 0], bound[a > 0])
            np.minimum.at(ubs, cols[a < 0], bound[a < 0])
            if (lbs > ubs).any():
                j = int(np.argmax(lbs > ubs))
                raise ModelError(f"{name}: {self.var_name(j)} >= 0 contradicts its bounds")
            self._lb, self._ub = [lbs], [ubs]
        if (~single).any():
            self.add(e[np.flatnonzero(~single)] >= 0.0, name)

    def add_soc(self, t, x, name: str = "soc") -> None:
        """``||x|| <= t`` for an affine scalar ``t`` and affine vector ``x``."""
        G = vstack([as_affine(t), as_affine(x)])
        if as_affine(t).size != 1:
            raise ModelError(f"{name}: the cone's bound t must be a scalar expression")
        self._check_width(G, name)
        self._cones.append(("soc", G, name))

    def add_rsoc(self, u, v, x, name: str = "rsoc") -> None:
        """``||x||^2 <= u v`` with ``u, v >= 0`` (u, v affine scalars)."""
        if as_affine(u).size != 1 or as_affine(v).size != 1:
            raise ModelError(f"{name}: u and v must be scalar expressions")
        G = vstack([as_affine(u), as_affine(v), as_affine(x)])
        self._check_width(G, name)
        self._cones.append(("rsoc", G, name))

    def exactly_one(self, var: Var, axis=None, name: str = "one") -> None:
        """Exactly one of the binaries is 1 (along ``axis``, or over all of ``var``)."""
        self.add(var.sum(axis) == 1.0, name)

    def implies(self, z: Var, constraint: Constraint, when: int = 1, name: str = "implies") -> None:
        """``z == when  =>  constraint``, row-wise; written as big-M rows at compile time.

        M comes from interval arithmetic over the variables' bounds (thesis 5.3.2); a variable
        with an infinite bound on the side needed is a :class:`UnboundedBigMError` here.
        """
        if not isinstance(constraint, Constraint):
            raise ModelError("implies takes a Constraint built with <=, >= or ==")
        if when not in (0, 1):
            raise ModelError("implies: `when` must be 0 or 1")
        self._check_vars(z, name)
        zi = np.asarray(z.idx).reshape(-1)
        kind = self.kind
        if zi.size and (kind[zi] != KINDS["binary"]).any():
            raise ModelError(f"implies: {z.name!r} must be binary")
        m = constraint.size
        if zi.size == 1:
            zi = np.repeat(zi, m)
        if zi.size != m:
            raise ModelError(f"implies: {zi.size} binaries for {m} rows")
        self._check_width(constraint.expr, name)
        imp = Implication(zi, when, constraint.expr, constraint.lo, constraint.hi, name)
        interval_M(imp, self.lb, self.ub, self.var_name)  # raises now if a bound is missing
        self._implications.append(imp)

    def complementarity(self, f, g, name: str = "comp") -> Var:
        """``0 <= f  _|_  g >= 0`` row-wise with one binary per pair (thesis eq. 5.5).

        Returns the binaries z: z = 1 => f = 0, z = 0 => g = 0.
        """
        f, g = as_affine(f), as_affine(g)
        if f.size != g.size:
            raise ModelError(f"{name}: f has {f.size} rows, g has {g.size}")
        z = self.add_vars(f.size, kind="binary", name=f"{name}.z")
        self.add_nonnegative(f, f"{name}.f")
        self.add_nonnegative(g, f"{name}.g")
        self.implies(z, f <= 0.0, when=1, name=f"{name}.f0")
        self.implies(z, g <= 0.0, when=0, name=f"{name}.g0")
        return z

    # -- cost -----------------------------------------------------------------------------
    def add_cost_squares(self, expr, weight=1.0) -> None:
        """Add ``sum_i weight_i * expr_i^2`` (weights >= 0)."""
        e = as_affine(expr)
        w = _vector(weight, e.size, "cost weights")
        if (w < 0).any():
            raise ModelError("cost weights must be non-negative (convex cost)")
        self._check_width(e, "cost")
        self._squares.append((e, w))

    def add_cost_quadform(self, expr, Q) -> None:
        """Add ``expr' Q expr`` for a symmetric positive semidefinite ``Q`` (factored into squares)."""
        e = as_affine(expr)
        Q = np.asarray(Q, dtype=float)
        if Q.shape != (e.size, e.size) or not np.isfinite(Q).all():
            raise ModelError(f"quadratic form: Q must be finite {e.size}x{e.size}")
        R, w = psd_squares(Q)
        if w.size:
            self.add_cost_squares(R @ e, w)

    def add_cost_linear(self, expr) -> None:
        """Add the sum of the entries of ``expr`` (its constant included)."""
        e = as_affine(expr)
        self._check_width(e, "cost")
        self._linear.append(e.sum())

    def add_cost_constant(self, value: float) -> None:
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ModelError(f"cost constant must be a number, not {value!r}") from None
        if not np.isfinite(value):
            raise ModelError("cost constant must be finite")
        self._const += value

    # -- compile --------------------------------------------------------------------------
    def compile(self, tighten: str = "none") -> StandardForm:
        """Standard form for the back-ends; ``tighten`` in {"none", "propagate", "lp", "probe"}.

        Bound tightening runs before big-M is computed, so M shrinks with the bounds;
        "probe" compiles as "propagate", then probes the binaries (:func:`.probing.probe`).
        """
        if tighten not in TIGHTEN:
            raise ModelError(f"tighten must be one of {', '.join(TIGHTEN)}, not {tighten!r}")
        if tighten == "probe":
            std = self.compile("propagate")
            try:
                probed = probe(std)
            except InfeasibleBounds as err:  # as for the bounds: solve() reports it
                return replace(std, bigm=replace(std.bigm, tighten="probe", infeasible=str(err)))
            return replace(probed.std, bigm=replace(std.bigm, tighten="probe",
                                                    time=std.bigm.time + probed.time))
        n = self.n
        lb, ub, integer = self.lb, self.ub, self.kind > 0
        A_rows, lo, hi, row_names = self._linear_rows(n)
        t0 = time.perf_counter()
        M0 = None                             # big-M before tightening (the report's); = M if none
        tightened, infeasible = 0, ""
        if tighten != "none":
            M0 = np.concatenate([interval_M(i, lb, ub, self.var_name)
                                 for i in self._implications]) \
                if self._implications else np.zeros(0)
            try:
                lb, ub, tightened = tighten_bounds(A_rows, lo, hi, lb, ub, integer,
                                                   self._implications, use_lp=(tighten == "lp"))
            except InfeasibleBounds as err:  # keep the given bounds; solve() reports it
                infeasible = str(err)
        bm_A, bm_hi, M, bm_names = bigm_rows(self._implications, n, lb, ub, self.var_name)
        report = BigMReport(bm_names, M if M0 is None else M0, M, tighten, tightened,
                            time.perf_counter() - t0, infeasible)
        if bm_A.shape[0]:
            row_names.append((A_rows.shape[0], "bigm"))
        A = sp.vstack([A_rows, bm_A], format="csr")
        cones = [Cone(k, G.widened(n), G.c.copy(), nm) for k, G, nm in self._cones]
        if self._squares:
            F = vstack([e for e, _ in self._squares]).widened(n)
            g = np.concatenate([e.c for e, _ in self._squares])
            w = np.concatenate([w for _, w in self._squares])
        else:
            F, g, w = sp.csr_array((0, n)), np.zeros(0), np.zeros(0)
        q = np.zeros(n)
        c0 = self._const
        for e in self._linear:
            q += e.widened(n).toarray().reshape(-1)
            c0 += float(e.c[0])
        return StandardForm(lb, ub, integer, A, np.concatenate([lo, np.full(bm_hi.size, -np.inf)]),
                            np.concatenate([hi, bm_hi]), cones, F, g, w, q, c0,
                            VarNames(list(self._blocks)), report, self.problem_class, row_names)

    def _linear_rows(self, n):
        if not self._rows:
            return sp.csr_array((0, n)), np.zeros(0), np.zeros(0), []
        names, start = [], 0
        for e, _, _, nm in self._rows:
            names.append((start, nm))
            start += e.size
        A = vstack([e for e, _, _, _ in self._rows]).widened(n)   # one sparse conversion
        return (A, np.concatenate([r[1] for r in self._rows]),
                np.concatenate([r[2] for r in self._rows]), names)

    def _check_width(self, e: Affine, name: str) -> None:
        if e.model is not None and e.model is not self:
            raise ModelError(f"{name}: model {self.name!r} was given {describe(e)}, another "
                             f"model; build its rows from its own variables")
        if e.width > self.n:
            raise ModelError(f"{name}: expression refers to variables not in this model")

    def _check_vars(self, var: Var, name: str) -> None:
        if not isinstance(var, Var):
            raise ModelError(f"{name}: expected a Var of this model, got {type(var).__name__}")
        self._check_width(var.expr, name)


def _shape(shape, name) -> tuple[int, ...]:
    dims = (shape,) if np.ndim(shape) == 0 else tuple(shape)
    if not all(isinstance(d, (int, np.integer)) and not isinstance(d, bool) and d >= 0
               for d in dims):
        raise ModelError(f"variable block {name!r}: shape {shape!r} must be an int or a tuple "
                         f"of ints >= 0")
    return tuple(int(d) for d in dims)


def _vector(value, size, what):
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()
    except (ValueError, TypeError):
        raise ModelError(f"{what}: expected a number or {size} numbers, got shape "
                         f"{np.shape(value)}") from None
    if not np.isfinite(arr).all():
        raise ModelError(f"{what}: NaN or infinite value")
    return arr
