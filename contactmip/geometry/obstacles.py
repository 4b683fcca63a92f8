"""A validated set of convex obstacles, stored as a padded vertex tensor for vectorised tests.

Obstacles may be vertex arrays (k x n) or `Polytope`s (H-form), in any dimension n >= 1. Each is
checked: finite, of the common dimension, non-empty and full-dimensional (a flat obstacle has no
interior and is rejected, with its index in the message).
"""
from __future__ import annotations

from functools import cached_property
from typing import Iterable, Sequence

import numpy as np

from .closest_point import closest_point_to_origin
from .errors import (DegeneratePolytopeError, DimensionMismatchError, EmptyPolytopeError,
                     GeometryError, NonFiniteInputError)
from .polytope import Polytope, affine_rank


class ObstacleSet:
    """N convex obstacles; `vertices` is (N, K, n), shorter vertex lists padded by repetition."""

    def __init__(self, obstacles: Iterable, dim: int | None = None):
        items = list(obstacles)
        vertex_lists = []
        for i, ob in enumerate(items):
            V = self._vertices_of(i, ob)
            if dim is None:
                dim = V.shape[1]
            if V.shape[1] != dim:
                raise DimensionMismatchError(f"obstacle {i} has dimension {V.shape[1]}, "
                                             f"expected {dim}")
            if V.shape[0] < dim + 1 or affine_rank(V) < dim:
                raise DegeneratePolytopeError(
                    f"obstacle {i} is flat: its {V.shape[0]} vertices do not span R^{dim}; "
                    f"give it some thickness")
            vertex_lists.append(V)
        if dim is None:
            raise GeometryError("an empty obstacle list needs an explicit dimension")
        self.dim = dim
        k = max((V.shape[0] for V in vertex_lists), default=1)
        tensor = np.empty((len(vertex_lists), k, dim))
        for i, V in enumerate(vertex_lists):
            tensor[i, :V.shape[0]] = V
            tensor[i, V.shape[0]:] = V[0]
        self.vertices = tensor
        self.counts = np.array([V.shape[0] for V in vertex_lists], dtype=int)
        self.lower = tensor.min(axis=1) if len(tensor) else np.empty((0, dim))
        self.upper = tensor.max(axis=1) if len(tensor) else np.empty((0, dim))
        self._given = [ob if isinstance(ob, Polytope) else None for ob in items]

    @staticmethod
    def _vertices_of(i: int, ob) -> np.ndarray:
        if isinstance(ob, Polytope):
            try:
                return ob.vertices
            except EmptyPolytopeError as exc:
                raise EmptyPolytopeError(f"obstacle {i}: {exc}") from exc
            except DegeneratePolytopeError as exc:
                raise DegeneratePolytopeError(f"obstacle {i}: {exc}") from exc
        V = np.asarray(ob, dtype=float)
        if V.ndim != 2:
            raise DimensionMismatchError(f"obstacle {i} must be a (k, n) vertex array or a "
                                         f"Polytope, got shape {V.shape}")
        if V.shape[0] == 0:
            raise EmptyPolytopeError(f"obstacle {i} has no vertices")
        if not np.all(np.isfinite(V)):
            raise NonFiniteInputError(f"obstacle {i} has NaN or infinite vertices")
        return V

    def __len__(self) -> int:
        return self.vertices.shape[0]

    def __getitem__(self, i: int) -> np.ndarray:
        return self.vertices[i, :self.counts[i]]

    @cached_property
    def polytopes(self) -> list[Polytope]:
        """Each obstacle in H-form (the given Polytope, or the hull of the given vertices)."""
        return [g if g is not None else Polytope.from_vertices(self[i])
                for i, g in enumerate(self._given)]

    def distance_lower_bounds(self, points: np.ndarray, chunk: int = 2_000_000) -> np.ndarray:
        """For each point, min over obstacles of max_i (a_i^T x - b_i): negative inside one, and
        a lower bound on the Euclidean distance to the nearest obstacle otherwise (thesis 3.2.1)."""
        P = np.atleast_2d(points)
        out = np.full(P.shape[0], np.inf)
        if not len(self):
            return out
        A, b = padded_hform(self.polytopes)
        step = max(1, chunk // max(1, A.shape[1] * P.shape[0]))
        for s in range(0, A.shape[0], step):
            viol = np.einsum("pn,omn->pom", P, A[s:s + step]) - b[s:s + step][None]
            out = np.minimum(out, viol.max(axis=2).min(axis=1))
        return out

    def colliding(self, point: np.ndarray, margin: float = 0.0, tol: float = 1e-9) -> np.ndarray:
        """Indices of obstacles within `margin` of `point` (exact: bounding boxes, then the
        closest point of each candidate's hull)."""
        near = np.all((self.lower - margin - tol <= point) & (point <= self.upper + margin + tol),
                      axis=1)
        hits = []
        for i in np.flatnonzero(near):
            y = closest_point_to_origin(self[i] - point)
            if np.linalg.norm(y) <= margin + tol * max(1.0, float(np.abs(point).max())):
                hits.append(int(i))
        return np.array(hits, dtype=int)


def padded_hform(polytopes: Sequence[Polytope]) -> tuple[np.ndarray, np.ndarray]:
    """Stack H-forms into (N, M, n) and (N, M), padding each by repeating its first row."""
    m = max(p.n_faces for p in polytopes)
    n = polytopes[0].dim
    A = np.empty((len(polytopes), m, n))
    b = np.empty((len(polytopes), m))
    for i, p in enumerate(polytopes):
        A[i, :p.n_faces], b[i, :p.n_faces] = p.A, p.b
        A[i, p.n_faces:], b[i, p.n_faces:] = p.A[0], p.b[0]
    return A, b


def as_obstacle_set(obstacles, dim: int) -> ObstacleSet:
    """`obstacles` as an ObstacleSet of dimension `dim` (re-used if it already is one)."""
    if isinstance(obstacles, ObstacleSet):
        if obstacles.dim != dim:
            raise DimensionMismatchError(f"obstacles have dimension {obstacles.dim}, expected {dim}")
        return obstacles
    return ObstacleSet(obstacles, dim)
