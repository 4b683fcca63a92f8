"""Convex polytopes in H-form {x : A x <= b} with unit-normalised rows (thesis 2.2.1, eq. 2.1)."""
from __future__ import annotations

from functools import cached_property
import math

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from .errors import (DegeneratePolytopeError, DimensionMismatchError, EmptyPolytopeError,
                     NonFiniteInputError, UnboundedPolytopeError)
from .lp import solve_lp

# rows whose normal is shorter than this (relative to the largest row) are treated as 0 x <= b
ZERO_ROW = 1e-12


def as_finite(name: str, value, ndim: int) -> np.ndarray:
    """`value` as a float array of `ndim` dimensions, or a typed error naming `name`."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim != ndim:
        raise DimensionMismatchError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteInputError(f"{name} holds NaN or infinite entries")
    return arr


class Polytope:
    """{x : A x <= b}; rows are scaled to unit norm so A x - b is a signed distance to each face."""

    def __init__(self, A, b):
        A = as_finite("A", A, 2)
        b = as_finite("b", b, 1)
        if A.shape[0] != b.shape[0]:
            raise DimensionMismatchError(f"A has {A.shape[0]} rows but b has {b.shape[0]}")
        if A.shape[1] < 1:
            raise DimensionMismatchError("a polytope needs dimension >= 1")
        norms = np.linalg.norm(A, axis=1)
        scale = max(norms.max(initial=0.0), 1.0)
        zero = norms <= ZERO_ROW * scale
        if np.any(b[zero] < 0):
            raise EmptyPolytopeError(f"row {int(np.flatnonzero(zero & (b < 0))[0])} reads 0 <= "
                                     f"{b[zero & (b < 0)][0]:g}: the polytope is empty")
        keep = ~zero
        self.A = A[keep] / norms[keep, None]
        self.b = b[keep] / norms[keep]
        self.A.setflags(write=False)
        self.b.setflags(write=False)

    # ---- constructors -------------------------------------------------------------------------
    @classmethod
    def from_box(cls, lower, upper) -> "Polytope":
        """The axis-aligned box lower <= x <= upper."""
        lo, hi = as_finite("lower", lower, 1), as_finite("upper", upper, 1)
        if lo.shape != hi.shape:
            raise DimensionMismatchError(f"lower has {lo.size} entries, upper {hi.size}")
        if np.any(hi <= lo):
            i = int(np.flatnonzero(hi <= lo)[0])
            raise DegeneratePolytopeError(f"box side {i} has upper {hi[i]:g} <= lower {lo[i]:g}")
        eye = np.eye(lo.size)
        return cls(np.vstack([eye, -eye]), np.concatenate([hi, -lo]))

    @classmethod
    def from_vertices(cls, vertices) -> "Polytope":
        """Convex hull of the rows of `vertices` (k x n); it must be full-dimensional."""
        V = as_finite("vertices", vertices, 2)
        n = V.shape[1]
        if V.shape[0] < n + 1:
            raise DegeneratePolytopeError(
                f"{V.shape[0]} vertices cannot span a {n}-D polytope (need at least {n + 1})")
        if n == 1:
            return cls(np.array([[1.0], [-1.0]]), np.array([V.max(), -V.min()]))
        if affine_rank(V) < n:
            raise DegeneratePolytopeError(f"vertices lie in a lower-dimensional affine subspace "
                                          f"of R^{n}; give the obstacle some thickness")
        try:
            hull = ConvexHull(V)
        except QhullError as exc:
            raise DegeneratePolytopeError(f"qhull could not build the hull: {exc}") from exc
        eq = unique_rows(hull.equations)
        return cls(eq[:, :-1], -eq[:, -1])

    # ---- basic properties ---------------------------------------------------------------------
    @property
    def dim(self) -> int:
        return self.A.shape[1]

    @property
    def n_faces(self) -> int:
        return self.A.shape[0]

    def __repr__(self) -> str:
        return f"Polytope(dim={self.dim}, faces={self.n_faces})"

    def violation(self, points) -> np.ndarray:
        """max_i (a_i^T x - b_i) per point: < 0 inside, and a lower bound on the distance outside."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        if P.shape[-1] != self.dim:
            raise DimensionMismatchError(f"points have dimension {P.shape[-1]}, polytope {self.dim}")
        if self.n_faces == 0:
            return np.full(P.shape[0], -np.inf)
        return (P @ self.A.T - self.b).max(axis=1)

    def contains(self, points, tol: float = 1e-9):
        """True where A x <= b + tol; a bool for one point, an array for a (k, n) stack."""
        arr = np.asarray(points, dtype=float)
        inside = self.violation(arr) <= tol
        return bool(inside[0]) if arr.ndim == 1 else inside

    def intersection(self, other: "Polytope") -> "Polytope":
        if other.dim != self.dim:
            raise DimensionMismatchError(f"dimensions {self.dim} and {other.dim} differ")
        return Polytope(np.vstack([self.A, other.A]), np.concatenate([self.b, other.b]))

    # ---- derived geometry (cached: the type is immutable) -------------------------------------
    @cached_property
    def chebyshev_ball(self) -> tuple[np.ndarray, float]:
        """(centre, radius) of the largest inscribed ball: max r s.t. a_i^T x + r <= b_i (LP).

        Raises EmptyPolytopeError if infeasible, UnboundedPolytopeError if the radius is infinite.
        """
        n = self.dim
        c = np.zeros(n + 1)
        c[-1] = -1.0
        A_ub = np.hstack([self.A, np.ones((self.n_faces, 1))])
        status, x = solve_lp(c, A_ub, self.b, nonneg=np.array([n]))
        if status == "infeasible":
            raise EmptyPolytopeError(f"the {n}-D polytope with {self.n_faces} faces is empty")
        if status == "unbounded":
            raise UnboundedPolytopeError(f"the {n}-D polytope holds balls of any radius")
        centre = x[:n]
        # exact radius at the returned centre (the LP value carries solver tolerance)
        radius = float(np.min(self.b - self.A @ centre)) if self.n_faces else math.inf
        return centre, max(radius, 0.0)

    @cached_property
    def is_bounded(self) -> bool:
        """True iff no ray lies in the polytope: rank A = n and some lambda >= 1 has A^T lambda = 0
        (Stiemke's lemma: the rows then positively span R^n)."""
        if self.n_faces <= self.dim or np.linalg.matrix_rank(self.A) < self.dim:
            return False
        m = self.n_faces
        A_ub = np.vstack([self.A.T, -self.A.T, -np.eye(m)])
        b_ub = np.concatenate([np.zeros(2 * self.dim), -np.ones(m)])
        return solve_lp(np.zeros(m), A_ub, b_ub)[0] == "optimal"

    @cached_property
    def vertices(self) -> np.ndarray:
        """Vertices (k x n) by halfspace intersection around the Chebyshev centre."""
        centre, radius = self.chebyshev_ball           # raises first if the polytope is empty
        if not self.is_bounded:
            raise UnboundedPolytopeError(f"the {self.dim}-D polytope is unbounded: it has no "
                                         f"finite vertex set")
        scale = max(1.0, float(np.abs(centre).max(initial=0.0)))
        if radius <= 1e-12 * scale:
            raise DegeneratePolytopeError(f"the polytope has no interior (Chebyshev radius "
                                          f"{radius:.3g}); it has no full-dimensional vertex set")
        if self.dim == 1:
            a = self.A[:, 0]
            return np.array([[np.min(self.b[a > 0] / a[a > 0])],
                             [np.max(self.b[a < 0] / a[a < 0])]])
        try:
            hs = HalfspaceIntersection(np.hstack([self.A, -self.b[:, None]]), centre)
        except QhullError as exc:
            raise UnboundedPolytopeError(f"halfspace intersection failed (is the polytope "
                                         f"bounded?): {exc}") from exc
        V = hs.intersections
        if not np.all(np.isfinite(V)):
            raise UnboundedPolytopeError("the polytope is unbounded: it has vertices at infinity")
        return unique_rows(V, decimals=10)

    @cached_property
    def volume(self) -> float:
        """Lebesgue measure (qhull on the vertices)."""
        V = self.vertices
        if self.dim == 1:
            return float(V.max() - V.min())
        return float(ConvexHull(V).volume)

    def contains_polytope(self, other: "Polytope", tol: float = 1e-9) -> bool:
        """True iff every vertex of `other` satisfies A x <= b + tol (exact for bounded `other`)."""
        return bool(np.all(self.contains(other.vertices, tol)))

    def reduced(self, tol: float = 1e-9) -> "Polytope":
        """The same set without redundant rows: a facet row touches at least `dim` vertices."""
        V = self.vertices
        on_face = np.abs(V @ self.A.T - self.b) <= tol * max(1.0, float(np.abs(V).max()))
        keep = on_face.sum(axis=0) >= self.dim
        rows = unique_rows(np.hstack([self.A[keep], self.b[keep, None]]))
        return Polytope(rows[:, :-1], rows[:, -1])


def affine_rank(V: np.ndarray, rtol: float = 1e-9) -> int:
    """Rank of the affine hull of the rows of V."""
    D = V - V.mean(axis=0)
    s = np.linalg.svd(D, compute_uv=False)
    return int(np.sum(s > rtol * max(s.max(initial=0.0), 1e-300)))


def unique_rows(M: np.ndarray, decimals: int = 12) -> np.ndarray:
    """Rows of M without (numerically) repeated ones, in first-seen order."""
    _, idx = np.unique(np.round(M, decimals), axis=0, return_index=True)
    return M[np.sort(idx)]
