"""Ellipsoids {C u + d : ||u|| <= 1} and the maximum-volume ellipsoid inscribed in a polytope.

The inscribed ellipsoid is the second step of the IRIS loop (thesis 2.2.1; Deits & Tedrake 2014,
sec. 3.2): max log det C s.t. ||C a_i|| <= b_i - a_i^T d. We solve it with Clarabel over a
lower-triangular factor L of the shape matrix (E = {L u + d}, C = (L L^T)^(1/2)): each face is one
second-order cone ||L^T a_i|| <= b_i - a_i^T d and log det L = sum_j log L_jj is one exponential
cone per diagonal entry, so no semidefinite cone is needed and the optimum is global.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math

import clarabel
import numpy as np
import scipy.sparse as sp

from .errors import DimensionMismatchError, GeometryError, SolverError, UnboundedPolytopeError
from .lp import csc, settings
from .polytope import Polytope, as_finite


def unit_ball_volume(n: int) -> float:
    return math.pi ** (n / 2) / math.gamma(n / 2 + 1)


class Ellipsoid:
    """{C u + d : ||u|| <= 1}, C symmetric positive definite."""

    def __init__(self, C, d):
        C = as_finite("C", C, 2)
        d = as_finite("d", d, 1)
        if C.shape != (d.size, d.size):
            raise DimensionMismatchError(f"C has shape {C.shape}, d has {d.size} entries")
        C = 0.5 * (C + C.T)
        w = np.linalg.eigvalsh(C)
        if w.min() <= 0:
            raise GeometryError(f"C must be positive definite (smallest eigenvalue {w.min():.3g})")
        self.C, self.d = C, d
        self.C.setflags(write=False)
        self.d.setflags(write=False)

    @classmethod
    def ball(cls, centre, radius: float) -> "Ellipsoid":
        centre = as_finite("centre", centre, 1)
        return cls(radius * np.eye(centre.size), centre)

    @property
    def dim(self) -> int:
        return self.d.size

    def __repr__(self) -> str:
        return f"Ellipsoid(dim={self.dim}, volume={self.volume:.4g})"

    @property
    def volume(self) -> float:
        return unit_ball_volume(self.dim) * float(np.linalg.det(self.C))

    def contains(self, points, tol: float = 1e-9):
        """True where ||C^-1 (x - d)|| <= 1 + tol."""
        arr = np.asarray(points, dtype=float)
        P = np.atleast_2d(arr)
        if P.shape[1] != self.dim:
            raise DimensionMismatchError(f"points have dimension {P.shape[1]}, ellipsoid {self.dim}")
        y = np.linalg.solve(self.C, (P - self.d).T)
        inside = np.linalg.norm(y, axis=0) <= 1 + tol
        return bool(inside[0]) if arr.ndim == 1 else inside

    def support(self, directions) -> np.ndarray:
        """h(a) = max_{x in E} a^T x = ||C a|| + a^T d for each row a."""
        D = np.atleast_2d(np.asarray(directions, dtype=float))
        return np.linalg.norm(D @ self.C, axis=1) + D @ self.d

    def inside(self, polytope: Polytope, tol: float = 1e-9) -> bool:
        """True iff the ellipsoid lies in the polytope: ||C a_i|| + a_i^T d <= b_i + tol (exact)."""
        if polytope.dim != self.dim:
            raise DimensionMismatchError(f"dimensions {self.dim} and {polytope.dim} differ")
        return bool(np.all(self.support(polytope.A) <= polytope.b + tol))


@dataclass(frozen=True)
class EllipsoidOptions:
    """Solver settings for `inscribed_ellipsoid` (the originals used MOSEK defaults; ours below).

    tolerance: Clarabel's feasibility and gap tolerances (our choice 1e-10; Clarabel's default 1e-8 leaves the centre
        of a triangle off by 1e-4, the objective being flat there), applied to the
        problem in the rescaled frame, hence relative to the polytope's size.
    max_shrink: the answer is certified inside the polytope by shrinking it about its centre if
        needed; a shrink by more than this fraction means the solve went wrong and raises
        SolverError (our choice, 1e-6 = a hundred times the tolerance).
    max_condition: if the answer, seen in the frame it was solved in, has semi-axes in a ratio
        (or a growth) above this, the problem is solved again in the answer's own frame, where it
        is a unit ball; thin polytopes need this (our choice, 1e3).
    max_rounds: cap on those re-solves (our choice, 4).
    """
    tolerance: float = 1e-10
    max_shrink: float = 1e-6
    max_condition: float = 1e3
    max_rounds: int = 4


def inscribed_ellipsoid(polytope: Polytope, options: EllipsoidOptions = EllipsoidOptions(),
                        frame: Ellipsoid | None = None) -> Ellipsoid:
    """Maximum-volume ellipsoid inside `polytope` (thesis 2.2.1; Deits & Tedrake 2014, eq. 6).

    The problem is solved in the affine frame of `frame` (an ellipsoid inside the polytope, e.g.
    the previous IRIS ellipsoid) or, by default, of the Chebyshev ball: centre moved to the origin
    and scaled by the radius, so tiny polytopes are solved at unit scale. If the answer is badly
    conditioned in that frame (a thin polytope) it is solved again in its own frame. The answer is
    checked: it lies in the polytope (after a shrink of at most `options.max_shrink`) and is at
    least as large as the frame, which is feasible.
    """
    A, b = polytope.A, polytope.b
    if not polytope.is_bounded:
        raise UnboundedPolytopeError(f"the {polytope.dim}-D polytope is unbounded, and so are "
                                     f"its inscribed ellipsoids")
    if frame is None or not frame.inside(polytope):
        centre, radius = polytope.chebyshev_ball
        if radius <= 0:
            raise GeometryError("the polytope has no interior: no ellipsoid of positive volume fits")
        frame = Ellipsoid.ball(centre, radius)
    F, f = frame.C, frame.d
    det_frame = float(np.linalg.det(F))
    for _ in range(options.max_rounds):
        AF = A @ F                                   # in the frame y: A F y <= b - A f
        norms = np.linalg.norm(AF, axis=1)
        Ay, by = AF / norms[:, None], (b - A @ f) / norms
        L, dy = _solve_scaled(Ay, by, options.tolerance)
        margin = by - Ay @ dy                        # certificate: shrink about dy if needed
        reach = np.linalg.norm(Ay @ L, axis=1)
        shrink = float(np.min(margin / np.maximum(reach, 1e-300)))
        if shrink < 1 - options.max_shrink or np.any(margin <= 0):
            raise SolverError(f"Clarabel's ellipsoid violates the polytope (shrink {shrink:.3g})")
        L = L * min(shrink, 1.0)
        sv = np.linalg.svd(L, compute_uv=False)
        S, f = F @ L, f + F @ dy
        E = S @ S.T
        w, U = np.linalg.eigh(0.5 * (E + E.T))
        F = (U * np.sqrt(np.maximum(w, 0.0))) @ U.T
        if sv[0] <= options.max_condition * sv[-1] and sv[0] <= options.max_condition:
            break
    if np.linalg.det(F) < det_frame * (1 - 1e-6):
        raise SolverError("Clarabel's ellipsoid is smaller than the frame ellipsoid, which is "
                          "feasible: the solve is not optimal")
    return Ellipsoid(F, f)


def _solve_scaled(A: np.ndarray, b: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Clarabel on the unit-scale problem; returns (L lower triangular, d)."""
    m, n = A.shape
    rows_l, cols_l = np.tril_indices(n)               # L[k, j], k >= j, is variable number p
    nl = rows_l.size
    n_var = nl + 2 * n                                # [vec L, d, t]
    d0, t0 = nl, nl + n
    # second-order cones, one per face: (b_i - a_i^T d, L^T a_i); the cone block i has n + 1 rows
    base = np.arange(m) * (n + 1)
    r_d = np.repeat(base, n)
    c_d = np.tile(d0 + np.arange(n), m)
    v_d = A.ravel()
    # (L^T a_i)_j = sum_{k >= j} L[k, j] a_ik : row base+1+j, column p, value -a_ik
    r_l = (base[:, None] + 1 + cols_l[None, :]).ravel()
    c_l = np.tile(np.arange(nl), m)
    v_l = -A[:, rows_l].ravel()
    # exponential cones (t_j, 1, L_jj): y e^{x/y} <= z means t_j <= log L_jj
    e0 = m * (n + 1) + 3 * np.arange(n)
    diag_p = np.flatnonzero(rows_l == cols_l)
    r_e = np.concatenate([e0, e0 + 2])
    c_e = np.concatenate([t0 + np.arange(n), diag_p])
    v_e = -np.ones(2 * n)
    n_rows = m * (n + 1) + 3 * n
    M = csc(np.concatenate([r_d, r_l, r_e]), np.concatenate([c_d, c_l, c_e]),
            np.concatenate([v_d, v_l, v_e]), (n_rows, n_var))
    h = np.zeros(n_rows)
    h[base] = b
    h[e0 + 1] = 1.0
    q = np.zeros(n_var)
    q[t0:] = -1.0
    cones = [clarabel.SecondOrderConeT(n + 1)] * m + [clarabel.ExponentialConeT()] * n
    solver = clarabel.DefaultSolver(_zero_P(n_var), q, M, h, cones, settings(tol))
    sol = solver.solve()
    status = str(sol.status)
    if status not in ("Solved", "AlmostSolved"):
        raise SolverError(f"Clarabel returned {status} for the inscribed ellipsoid "
                          f"({m} faces, dimension {n})")
    x = np.asarray(sol.x)
    L = np.zeros((n, n))
    L[rows_l, cols_l] = x[:nl]
    return L, x[d0:t0]


@lru_cache(maxsize=16)
def _zero_P(n: int) -> sp.csc_matrix:
    return sp.csc_matrix((n, n))
