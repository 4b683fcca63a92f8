"""Vectorised affine expressions over a model's variables.

An :class:`Affine` is a vector of affine functions ``A x + c`` held as one sparse matrix, so
building thousands of rows never creates a Python object per element. :class:`Var` is a block
of model variables with a shape; arithmetic on it yields an :class:`Affine` over its flattened
entries. Comparisons (``<=``, ``>=``, ``==``) give a :class:`Constraint` for ``Model.add``.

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
    if np.isnan(arr).any():
        raise ModelError(f"{what}: NaN value")
    return arr


class Affine:
    """Vector of affine functions ``A @ x + c`` (``A`` sparse, rows = entries)."""

    __slots__ = ("A", "c")
    __array_ufunc__ = None  # let numpy defer to our reflected operators
    __hash__ = None

    def __init__(self, A, c=None):
        A = sp.csr_array(A, dtype=float)
        if c is None:
            c = np.zeros(A.shape[0])
        c = np.asarray(c, dtype=float).reshape(-1)
        if c.size != A.shape[0]:
            raise ModelError(f"affine expression: {A.shape[0]} rows but {c.size} constants")
        if not np.isfinite(A.data).all() or not np.isfinite(c).all():
            raise ModelError("affine expression: NaN or infinite coefficient")
        self.A = A
        self.c = c

    # -- construction -------------------------------------------------------------------
    @staticmethod
    def constant(values) -> "Affine":
        c = np.atleast_1d(np.asarray(values, dtype=float)).reshape(-1)
        return Affine(sp.csr_array((c.size, 0)), c)

    @property
    def size(self) -> int:
        return self.A.shape[0]

    @property
    def width(self) -> int:
        return self.A.shape[1]

    def widened(self, width: int) -> sp.csr_array:
        """``A`` with columns padded to ``width`` (variables added after it was built)."""
        if self.width == width:
            return self.A
        if self.width > width:
            raise ModelError("affine expression refers to variables beyond the model")
        A = self.A.copy()
        A.resize((self.size, width))
        return A

    # -- algebra ------------------------------------------------------------------------
    def _broadcast(self, size: int) -> "Affine":
        if self.size == size:
            return self
        if self.size != 1:
            raise ModelError(f"cannot combine expressions of sizes {self.size} and {size}")
        rows = np.zeros(size, dtype=int)
        return Affine(self.A[rows], np.repeat(self.c, size))

    def __add__(self, other) -> "Affine":
        other = as_affine(other, self.size)
        size = max(self.size, other.size)
        a, b = self._broadcast(size), other._broadcast(size)
        w = max(a.width, b.width)
        return Affine(a.widened(w) + b.widened(w), a.c + b.c)

    __radd__ = __add__

    def __neg__(self) -> "Affine":
        return Affine(-self.A, -self.c)

    def __sub__(self, other) -> "Affine":
        return self + (-as_affine(other, self.size))

    def __rsub__(self, other) -> "Affine":
        return (-self) + other

    def __mul__(self, other) -> "Affine":
        if isinstance(other, (Affine, Var)):
            raise ModelError("product of two expressions is not affine; use the quadratic cost")
        s = np.asarray(other, dtype=float)
        if s.ndim == 0:
            return Affine(self.A * float(s), self.c * float(s))
        s = _as_float_vector(s, self.size, "elementwise scale")
        return Affine(sp.diags_array(s) @ self.A, s * self.c)

    __rmul__ = __mul__

    def __truediv__(self, other) -> "Affine":
        return self * (1.0 / np.asarray(other, dtype=float))

    def __rmatmul__(self, M) -> "Affine":
        M = M if sp.issparse(M) else np.atleast_2d(np.asarray(M, dtype=float))
        if not np.isfinite(M.data if sp.issparse(M) else M).all():
            raise ModelError("matrix times expression: NaN or infinite coefficient")
        if M.shape[1] != self.size:
            raise ModelError(f"matrix with {M.shape[1]} columns times expression of size {self.size}")
        return Affine(sp.csr_array(M) @ self.A, M @ self.c)

    def __getitem__(self, key) -> "Affine":
        rows = np.arange(self.size)[key]
        rows = np.atleast_1d(rows)
        return Affine(self.A[rows], self.c[rows])

    def sum(self) -> "Affine":
        return Affine(sp.csr_array(self.A.sum(axis=0).reshape(1, -1)), [self.c.sum()])

    def dot(self, w) -> "Affine":
        """Weighted sum ``w . self`` (a scalar expression)."""
        w = _as_float_vector(w, self.size, "dot weights")
        return Affine(sp.csr_array(w.reshape(1, -1)) @ self.A, [w @ self.c])

    def value(self, x: np.ndarray) -> np.ndarray:
        """Evaluate at a full variable vector ``x``."""
        x = np.asarray(x, dtype=float)
        return self.A @ x[: self.width] + self.c

    # -- comparisons give constraints -----------------------------------------------------
    def __le__(self, other) -> "Constraint":
        d = self - other
        return Constraint(Affine(d.A, np.zeros(d.size)), np.full(d.size, -np.inf), -d.c)

    def __ge__(self, other) -> "Constraint":
        d = self - other
        return Constraint(Affine(d.A, np.zeros(d.size)), -d.c, np.full(d.size, np.inf))

    def __eq__(self, other) -> "Constraint":  # type: ignore[override]
        d = self - other
        return Constraint(Affine(d.A, np.zeros(d.size)), -d.c, -d.c)

    def __repr__(self) -> str:
        return f"Affine(size={self.size}, nnz={self.A.nnz})"


class Var:
    """A block of model variables with a shape; ``idx`` holds their column indices."""

    __slots__ = ("idx", "name")
    __array_ufunc__ = None
    __hash__ = object.__hash__

    def __init__(self, idx: np.ndarray, name: str = "x"):
        self.idx = np.asarray(idx, dtype=np.int64)
        self.name = name

    @property
    def shape(self) -> tuple[int, ...]:
        return self.idx.shape

    @property
    def size(self) -> int:
        return self.idx.size

    def __getitem__(self, key) -> "Var":
        return Var(np.asarray(self.idx[key]), self.name)

    def reshape(self, *shape) -> "Var":
        return Var(self.idx.reshape(*shape), self.name)

    @property
    def T(self) -> "Var":
        return Var(self.idx.T, self.name)

    def flatten(self) -> "Var":
        return Var(self.idx.reshape(-1), self.name)

    @property
    def expr(self) -> Affine:
        flat = self.idx.reshape(-1)
        width = int(flat.max()) + 1 if flat.size else 0
        A = sp.csr_array((np.ones(flat.size), (np.arange(flat.size), flat)), shape=(flat.size, width))
        return Affine(A)

    def sum(self, axis=None) -> Affine:
        """Sum over ``axis`` (all entries when None); the result is flat."""
        if axis is None:
            return self.expr.sum()
        moved = np.moveaxis(self.idx, axis, -1)
        groups = moved.reshape(-1, moved.shape[-1])
        rows = np.repeat(np.arange(groups.shape[0]), groups.shape[1])
        cols = groups.reshape(-1)
        width = int(cols.max()) + 1 if cols.size else 0
        A = sp.csr_array((np.ones(cols.size), (rows, cols)), shape=(groups.shape[0], width))
        return Affine(A)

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
        return self.expr.__rmatmul__(M)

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
    if np.isnan(arr).any():
        raise ModelError("NaN constant in expression")
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    return Affine.constant(arr)


def vstack(parts) -> Affine:
    """Stack expressions (or Vars, or constants) into one longer expression."""
    parts = [as_affine(p) for p in parts]
    w = max((p.width for p in parts), default=0)
    return Affine(sp.vstack([p.widened(w) for p in parts], format="csr"),
                  np.concatenate([p.c for p in parts]))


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
