"""Vectorised affine expressions over a model's variables.

An :class:`Affine` is a vector of affine functions ``A x + c`` held as coefficient triplets, so
building thousands of rows never creates a Python object per element. :class:`Var` is a block
of model variables with a shape; arithmetic on it yields an :class:`Affine` over its flattened
entries. Comparisons (``<=``, ``>=``, ``==``) give a :class:`Constraint` for ``Model.add``.
Both remember the model their variables belong to (``model``; None for constants and for a
``Var`` made from bare column indices), so combining two models' variables, or adding one
model's rows to another, is a :class:`ModelError` instead of a silent mix-up of columns.

Neither class defines ``__len__``: numpy and scipy then leave ``A @ x`` to our ``__rmatmul__``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import ModelError


def _as_float_vector(value, size: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    arr = arr.reshape(-1)
    if arr.size == 1 and size != 1:
        arr = np.full(size, arr[0])
    if arr.size != size:
        raise ModelError(f"{what}: expected {size} values, got {arr.size}")
    if not np.isfinite(arr).all():
        raise ModelError(f"{what}: NaN or infinite value")
    return arr


def describe(e) -> str:
    """``x[3] of model 'plan'``: the first variable of an expression, for error messages."""
    if e.model is None:
        return "a variable"
    cols = e.cols if isinstance(e, Affine) else e.idx.reshape(-1)
    var = e.model.var_name(int(cols[0])) if len(cols) else "variables"
    return f"{var} of model {e.model.name!r}"


def common_model(parts):
    """The one model the variables of ``parts`` belong to (None if none says); two different
    models are a :class:`ModelError` naming a variable of each."""
    found = None
    for p in parts:
        if p.model is None or p.model is found:
            continue
        if found is not None:
            first = next(q for q in parts if q.model is found)
            raise ModelError(f"an expression mixes {describe(first)} with {describe(p)}; "
                             f"variables of different models cannot be combined")
        found = p.model
    return found


class Affine:
    """Vector of affine functions ``A @ x + c``, rows = entries.

    ``A`` is held as triplets (row, column, value) so that sums, scaling, indexing and stacking
    are numpy concatenations; the sparse matrix (duplicates summed) is formed on demand.
    """

    __slots__ = ("rows", "cols", "vals", "m", "c", "model")
    __array_ufunc__ = None  # let numpy defer to our reflected operators
    __hash__ = None

    def __init__(self, A, c=None):
        A = sp.coo_array(A)
        c = np.zeros(A.shape[0]) if c is None else np.asarray(c, dtype=float).reshape(-1)
        if c.size != A.shape[0]:
            raise ModelError(f"affine expression: {A.shape[0]} rows but {c.size} constants")
        vals = np.asarray(A.data, dtype=float)
        if not np.isfinite(vals).all() or not np.isfinite(c).all():
            raise ModelError("affine expression: NaN or infinite coefficient")
        self.rows, self.cols, self.vals = A.row.astype(np.int64), A.col.astype(np.int64), vals
        self.m, self.c, self.model = A.shape[0], c, None

    @classmethod
    def _of(cls, rows, cols, vals, m, c, model=None) -> "Affine":
        """Internal constructor from already-checked triplets."""
        e = object.__new__(cls)
        e.rows, e.cols, e.vals, e.m, e.c, e.model = rows, cols, vals, m, c, model
        return e

    # -- construction -------------------------------------------------------------------
    @staticmethod
    def constant(values) -> "Affine":
        c = np.atleast_1d(np.asarray(values, dtype=float)).reshape(-1)
        empty = np.zeros(0, dtype=np.int64)
        return Affine._of(empty, empty, np.zeros(0), c.size, c)

    @property
    def size(self) -> int:
        return self.m

    @property
    def width(self) -> int:
        """One more than the largest column index used."""
        return int(self.cols.max()) + 1 if self.cols.size else 0

    @property
    def A(self) -> sp.csr_array:
        return self.widened(self.width)

    def widened(self, width: int) -> sp.csr_array:
        """The coefficient matrix with ``width`` columns (duplicate entries summed)."""
        if self.width > width:
            raise ModelError("affine expression refers to variables beyond the model")
        return sp.csr_array((self.vals, (self.rows, self.cols)), shape=(self.m, width))

    # -- algebra ------------------------------------------------------------------------
    def _broadcast(self, size: int) -> "Affine":
        if self.m == size:
            return self
        if self.m != 1:
            raise ModelError(f"cannot combine expressions of sizes {self.m} and {size}")
        k = self.vals.size
        return Affine._of(np.repeat(np.arange(size), k), np.tile(self.cols, size),
                          np.tile(self.vals, size), size, np.repeat(self.c, size), self.model)

    def __add__(self, other) -> "Affine":
        other = as_affine(other, self.m)
        size = max(self.m, other.m)
        a, b = self._broadcast(size), other._broadcast(size)
        return Affine._of(np.concatenate([a.rows, b.rows]), np.concatenate([a.cols, b.cols]),
                          np.concatenate([a.vals, b.vals]), size, a.c + b.c,
                          common_model((a, b)))

    __radd__ = __add__

    def __neg__(self) -> "Affine":
        return Affine._of(self.rows, self.cols, -self.vals, self.m, -self.c, self.model)

    def __sub__(self, other) -> "Affine":
        return self + (-as_affine(other, self.m))

    def __rsub__(self, other) -> "Affine":
        return (-self) + other

    def __mul__(self, other) -> "Affine":
        if isinstance(other, (Affine, Var)):
            raise ModelError("product of two expressions is not affine; use the quadratic cost")
        s = np.asarray(other, dtype=float)
        if s.ndim == 0:
            if not np.isfinite(s):
                raise ModelError("scaling an expression by NaN or infinity")
            return Affine._of(self.rows, self.cols, self.vals * float(s), self.m, self.c * float(s),
                              self.model)
        s = _as_float_vector(s, self.m, "elementwise scale")
        return Affine._of(self.rows, self.cols, self.vals * s[self.rows], self.m, s * self.c,
                          self.model)

    __rmul__ = __mul__

    def __truediv__(self, other) -> "Affine":
        return self * (1.0 / np.asarray(other, dtype=float))

    def __rmatmul__(self, M) -> "Affine":
        M = M if sp.issparse(M) else np.atleast_2d(np.asarray(M, dtype=float))
        if not np.isfinite(M.data if sp.issparse(M) else M).all():
            raise ModelError("matrix times expression: NaN or infinite coefficient")
        if M.shape[1] != self.m:
            raise ModelError(f"matrix with {M.shape[1]} columns times expression of size {self.m}")
        P = sp.coo_array(sp.csr_array(M) @ self.A)
        return Affine._of(P.row.astype(np.int64), P.col.astype(np.int64), P.data, P.shape[0],
                          np.asarray(M @ self.c).reshape(-1), self.model)

    def __getitem__(self, key) -> "Affine":
        sel = np.atleast_1d(np.arange(self.m)[key])
        order = np.argsort(self.rows, kind="stable")
        counts = np.bincount(self.rows, minlength=self.m)
        starts = np.cumsum(counts) - counts
        lens = counts[sel]
        ends = np.cumsum(lens)
        src = order[np.repeat(starts[sel] - (ends - lens), lens) + np.arange(ends[-1] if sel.size else 0)]
        return Affine._of(np.repeat(np.arange(sel.size), lens), self.cols[src], self.vals[src],
                          sel.size, self.c[sel], self.model)

    def sum(self) -> "Affine":
        return Affine._of(np.zeros_like(self.rows), self.cols, self.vals, 1,
                          np.array([self.c.sum()]), self.model)

    def dot(self, w) -> "Affine":
        """Weighted sum ``w . self`` (a scalar expression)."""
        w = _as_float_vector(w, self.m, "dot weights")
        return Affine._of(np.zeros_like(self.rows), self.cols, self.vals * w[self.rows], 1,
                          np.array([w @ self.c]), self.model)

    def value(self, x: np.ndarray) -> np.ndarray:
        """Evaluate at a full variable vector ``x``."""
        x = np.asarray(x, dtype=float)
        return np.bincount(self.rows, self.vals * x[self.cols], minlength=self.m) + self.c

    # -- comparisons give constraints -----------------------------------------------------
    def _linear(self) -> "Affine":
        return Affine._of(self.rows, self.cols, self.vals, self.m, np.zeros(self.m), self.model)

    def __le__(self, other) -> "Constraint":
        d = self - other
        return Constraint(d._linear(), np.full(d.m, -np.inf), -d.c)

    def __ge__(self, other) -> "Constraint":
        d = self - other
        return Constraint(d._linear(), -d.c, np.full(d.m, np.inf))

    def __eq__(self, other) -> "Constraint":  # type: ignore[override]
        d = self - other
        return Constraint(d._linear(), -d.c, -d.c)

    def __repr__(self) -> str:
        return f"Affine(size={self.m}, nnz={self.vals.size})"


class Var:
    """A block of model variables with a shape; ``idx`` holds their column indices in
    ``model`` (the :class:`~.model.Model` that made them; None when built from bare indices)."""

    __slots__ = ("idx", "name", "model")
    __array_ufunc__ = None
    __hash__ = object.__hash__

    def __init__(self, idx: np.ndarray, name: str = "x", model=None):
        self.idx = np.asarray(idx, dtype=np.int64)
        self.name = name
        self.model = model

    @property
    def shape(self) -> tuple[int, ...]:
        return self.idx.shape

    @property
    def size(self) -> int:
        return self.idx.size

    def __getitem__(self, key) -> "Var":
        return Var(np.asarray(self.idx[key]), self.name, self.model)

    def reshape(self, *shape) -> "Var":
        return Var(self.idx.reshape(*shape), self.name, self.model)

    @property
    def T(self) -> "Var":
        return Var(self.idx.T, self.name, self.model)

    def flatten(self) -> "Var":
        return Var(self.idx.reshape(-1), self.name, self.model)

    @property
    def expr(self) -> Affine:
        flat = self.idx.reshape(-1)
        return Affine._of(np.arange(flat.size), flat, np.ones(flat.size), flat.size,
                          np.zeros(flat.size), self.model)

    def sum(self, axis=None) -> Affine:
        """Sum over ``axis`` (all entries when None); the result is flat."""
        if axis is None:
            return self.expr.sum()
        moved = np.moveaxis(self.idx, axis, -1)
        groups = moved.reshape(-1, moved.shape[-1])
        rows = np.repeat(np.arange(groups.shape[0]), groups.shape[1])
        return Affine._of(rows, groups.reshape(-1), np.ones(rows.size), groups.shape[0],
                          np.zeros(groups.shape[0]), self.model)

    # arithmetic goes through the flat expression; numeric operands broadcast to the Var's shape
    def _operand(self, o):
        if isinstance(o, (Affine, Var)):
            return o
        arr = np.asarray(o, dtype=float)
        if arr.ndim == 0:
            return arr
        try:
            return np.broadcast_to(arr, self.shape).reshape(-1)
        except ValueError:
            raise ModelError(f"cannot broadcast shape {arr.shape} to {self.name!r} {self.shape}") from None

    def __add__(self, o):
        return self.expr + self._operand(o)

    __radd__ = __add__

    def __sub__(self, o):
        return self.expr - self._operand(o)

    def __rsub__(self, o):
        return (-self.expr) + self._operand(o)

    def __neg__(self):
        return -self.expr

    def __mul__(self, o):
        return self.expr * self._operand(o)

    __rmul__ = __mul__

    def __truediv__(self, o):
        return self.expr / self._operand(o)

    def __rmatmul__(self, M):
        """M @ x: M's entries with their columns renamed to the Var's (no product needed)."""
        M = M if sp.issparse(M) else np.atleast_2d(np.asarray(M, dtype=float))
        if not np.isfinite(M.data if sp.issparse(M) else M).all():
            raise ModelError("matrix times expression: NaN or infinite coefficient")
        if M.shape[1] != self.size:
            raise ModelError(f"matrix with {M.shape[1]} columns times expression of size {self.size}")
        P = sp.coo_array(M)
        return Affine._of(P.row.astype(np.int64), self.idx.reshape(-1)[P.col].astype(np.int64),
                          np.asarray(P.data, dtype=float), P.shape[0], np.zeros(P.shape[0]),
                          self.model)

    def dot(self, w):
        return self.expr.dot(w)

    def __le__(self, o):
        return self.expr <= self._operand(o)

    def __ge__(self, o):
        return self.expr >= self._operand(o)

    def __eq__(self, o):  # type: ignore[override]
        return self.expr == self._operand(o)

    def __repr__(self) -> str:
        return f"Var({self.name!r}, shape={self.shape})"


def as_affine(value, size: int = 1) -> Affine:
    """Coerce a Var, Affine or numeric (scalar or vector) into an Affine."""
    if isinstance(value, Affine):
        return value
    if isinstance(value, Var):
        return value.expr
    arr = np.asarray(value, dtype=float)
    if not np.isfinite(arr).all():
        raise ModelError("NaN or infinite constant in expression")
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    return Affine.constant(arr)


def vstack(parts) -> Affine:
    """Stack expressions (or Vars, or constants) into one longer expression."""
    parts = [as_affine(p) for p in parts]
    offsets = np.cumsum([0] + [p.m for p in parts])
    return Affine._of(np.concatenate([p.rows + o for p, o in zip(parts, offsets)]),
                      np.concatenate([p.cols for p in parts]),
                      np.concatenate([p.vals for p in parts]), int(offsets[-1]),
                      np.concatenate([p.c for p in parts]), common_model(parts))


@dataclass
class Constraint:
    """``lo <= expr <= hi`` row-wise; ``expr`` has no constant (folded into lo/hi)."""

    expr: Affine
    lo: np.ndarray
    hi: np.ndarray

    @property
    def size(self) -> int:
        return self.expr.size

    def __bool__(self):  # guard against `if x == y:` on expressions
        raise TypeError("a Constraint has no truth value; pass it to Model.add")
