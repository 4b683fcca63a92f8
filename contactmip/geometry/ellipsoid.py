"""Ellipsoids {C u + d : ||u|| <= 1} and the certified maximum-volume ellipsoid in a polytope.

The inscribed ellipsoid is the second step of the IRIS loop (thesis 2.2.1; Deits & Tedrake 2014,
sec. 3.2): max log det C s.t. ||C a_i|| <= b_i - a_i^T d. `mvie.barrier_mvie` solves it; here
every answer is certified in the caller's coordinates before it is returned: each face is proven
to hold (rounding errors bounded), and a dual point bounds the optimum from above (the Lagrange
dual of Boyd & Vandenberghe's problem 8.4.2), so the certificate states how far from the
maximum volume the answer can be.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from .errors import DimensionMismatchError, GeometryError, SolverError, UnboundedPolytopeError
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
    """Settings of `inscribed_ellipsoid` (the originals used MOSEK's defaults; ours below).

    tolerance: the barrier method stops once its central-path gap 2 m / t, a bound on
        log(maximum volume / volume), is below this (our choice, 1e-11: below the 1e-10 the
        Clarabel solve used before, so IRIS's ellipsoids are never smaller than they were).
    max_gap: the largest certified gap an answer may carry; if every attempt ends above it,
        SolverError (our choice, 1e-6: rounding alone costs up to ~1e-7 on 1e-8-thin slivers).
    """
    tolerance: float = 1e-11
    max_gap: float = 1e-6

    def __post_init__(self):
        if not 0 < self.tolerance <= self.max_gap:
            raise GeometryError(f"EllipsoidOptions needs 0 < tolerance <= max_gap, got "
                                f"tolerance {self.tolerance!r}, max_gap {self.max_gap!r}")


@dataclass(frozen=True)
class EllipsoidCertificate:
    """Why an inscribed ellipsoid lies in its polytope and how far from the largest it can be.

    margin: proven lower bound on min_i (b_i - a_i^T d - ||C a_i||) over the polytope's rows
        (rounding errors bounded), >= 0: the ellipsoid is inside.
    gap: proven upper bound on log(maximum inscribed volume / this volume).
    lam, W: the dual point behind `gap`, one entry / row per face, ||W_i|| <= lam_i: the
        maximum of log det is at most lam^T b - log det sym(W^T A) - n when A^T lam = 0
        (a residual of A^T lam is bounded and added).
    method: the attempt that produced the ellipsoid (its starting frame).
    """
    margin: float
    gap: float
    lam: np.ndarray
    W: np.ndarray
    method: str


class InscribedEllipsoid(Ellipsoid):
    """An ellipsoid returned by `inscribed_ellipsoid`, with its certificate."""

    def __init__(self, C, d, certificate: EllipsoidCertificate):
        super().__init__(C, d)
        self.certificate = certificate


def inscribed_ellipsoid(polytope: Polytope, options: EllipsoidOptions = EllipsoidOptions(),
                        frame: Ellipsoid | None = None) -> InscribedEllipsoid:
    """Maximum-volume ellipsoid inside `polytope` (thesis 2.2.1; Deits & Tedrake 2014, eq. 6).

    The barrier method starts from `frame` (an ellipsoid inside the polytope, e.g. the previous
    IRIS ellipsoid), then if needed from the Chebyshev ball. Each answer is certified against the
    polytope's own rows (`EllipsoidCertificate`); the first with a gap within `options.max_gap`
    is returned, and never one smaller than a starting ellipsoid that is proven inside. A finite
    gap bounds every inscribed volume, so it proves the polytope bounded; only when no attempt
    succeeds is boundedness checked by an LP, to tell an unbounded polytope from a failure.
    """
    if frame is not None and frame.dim != polytope.dim:
        raise DimensionMismatchError(f"frame has dimension {frame.dim}, polytope {polytope.dim}")
    floor = None if frame is None else _fit(polytope.A, polytope.b, frame.C, frame.d)

    def starts():
        if frame is not None:
            yield "warm start", frame
        centre, radius = _chebyshev_ball(polytope)
        if radius <= 0:
            raise GeometryError("the polytope has no interior: no ellipsoid of positive volume "
                                "fits")
        yield "Chebyshev ball", Ellipsoid.ball(centre, radius)

    best, tried = None, []
    for method, start in starts():
        tried.append(method)
        answer = _attempt(polytope, start, method, options.tolerance, floor)
        if answer is not None and (best is None or answer.certificate.gap < best.certificate.gap):
            best = answer
        if best is not None and best.certificate.gap <= options.max_gap:
            return best
    if not polytope.is_bounded:
        raise UnboundedPolytopeError(f"the {polytope.dim}-D polytope is unbounded, and so are "
                                     f"its inscribed ellipsoids")
    gap = math.inf if best is None else best.certificate.gap
    raise SolverError(f"no inscribed ellipsoid certified within a log-volume gap of "
                      f"{options.max_gap:g} ({polytope.n_faces} faces, dimension {polytope.dim}; "
                      f"tried from {' and '.join(tried)}; best gap {gap:.3g})")


def _chebyshev_ball(polytope: Polytope) -> tuple[np.ndarray, float]:
    """The polytope's Chebyshev ball; if Clarabel's LP fails (seen on polytopes far from the
    origin), the same LP about a nearby point (least squares of A x = b) by HiGHS."""
    try:
        return polytope.chebyshev_ball
    except SolverError:
        pass
    from scipy.optimize import linprog
    A, b = polytope.A, polytope.b
    m, n = A.shape
    x0 = np.linalg.lstsq(A, b, rcond=None)[0]
    s, _ = _slacks(A, b, x0)
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.hstack([A, np.ones((m, 1))]), b_ub=s,
                  bounds=[(None, None)] * n + [(0, None)], method="highs")
    if res.status != 0:
        raise SolverError(f"the Chebyshev-ball LP failed in Clarabel and in HiGHS "
                          f"({res.message}; {m} faces, dimension {n})")
    centre = x0 + res.x[:n]
    return centre, max(float(np.min(_slacks(A, b, centre)[0])), 0.0)


def _attempt(polytope: Polytope, start: Ellipsoid, method: str, tolerance: float,
             floor: tuple | None) -> InscribedEllipsoid | None:
    """Barrier method from `start`; the largest of its answer, `start` (shrunk until proven
    inside) and `floor` (the caller's frame, so shrunk), certified; None if the start's centre
    is not inside or the numerics broke down."""
    A, b = polytope.A, polytope.b
    inside = _fit(A, b, start.C, start.d)
    if inside is None:
        return None
    from .mvie import barrier_mvie      # numba and its compiled loop load on first use only
    try:
        res = barrier_mvie(A, _slacks(A, b, start.d)[0], 0.9 * inside[0], tolerance)
        U, sv, _ = np.linalg.svd(res.L)
        C = (U * sv) @ U.T
        found = _fit(A, b, 0.5 * (C + C.T), start.d + res.shift)
    except np.linalg.LinAlgError:
        return None
    candidates = [c for c in (found, inside, floor) if c is not None]
    C, d = max(candidates, key=lambda cd: np.linalg.slogdet(cd[0])[1])
    return InscribedEllipsoid(C, d, certify(polytope, C, d, res.lam, res.W, method))


def certify(polytope: Polytope, C: np.ndarray, d: np.ndarray, lam: np.ndarray, W: np.ndarray,
            method: str) -> EllipsoidCertificate:
    """The certificate of the ellipsoid {C u + d} in `polytope` given a dual point (lam, W).

    margin: proven lower bound on min_i b_i - a_i^T d - ||C a_i||.
    gap: proven upper bound on log det C* - log det C over every inscribed {C* u + d*}, from the
    Lagrange dual of B&V 8.4.2: if ||W_i|| <= lam_i (lam is raised where rounding left it
    below) and H = sym(W^T A) > 0, then log det C* <= lam^T b - r^T d* - log det H - n with
    r = A^T lam. At d, lam^T b - r^T d* = lam^T s - r^T y with s = b - A d, y = d* - d and
    a_i^T y <= s_i; writing -r = sum_i lam_i beta_i a_i and tau = max(-beta_i) < 1,
    (1 - tau)(-r^T y) <= sum_i lam_i (beta_i + tau) s_i. Rounding errors are bounded to first
    order and added.
    """
    A, b = polytope.A, polytope.b
    m, n = A.shape
    s, s_err = _slacks(A, b, d)
    margin = float(np.min(s - s_err - _reach(A, C)))
    s_up = s + s_err
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(W))):
        return EllipsoidCertificate(margin, math.inf, lam, W, method)
    lam = np.maximum(lam, np.linalg.norm(W, axis=1) * (1 + _gamma(n + 2)))
    WA = W.T.astype(np.longdouble) @ A.astype(np.longdouble)
    H = 0.5 * (WA + WA.T)
    H_err = _gamma(m + 1, _EPS_LD) * 0.5 * (np.abs(W).T @ np.abs(A) + np.abs(A).T @ np.abs(W))
    r = A.T @ lam
    beta = np.linalg.lstsq(A.T * lam, -r, rcond=None)[0]     # -r = sum_i lam_i beta_i a_i
    tau = max(0.0, float(np.max(-beta)))
    if tau >= 0.5:
        return EllipsoidCertificate(margin, math.inf, lam, W, method)
    shift = float((lam * (beta + tau)) @ s_up) / (1 - tau)
    logdet_H, err_H = _logdet(H, H_err)
    logdet_C, err_C = _logdet(C, np.zeros_like(C))
    bound = float(lam @ s_up) + max(shift, 0.0)
    gap = bound - logdet_H - n - logdet_C
    rounding = (_gamma(m + 1) * bound + err_H + err_C
                + _gamma(4) * (bound + abs(logdet_H) + n + abs(logdet_C)))
    return EllipsoidCertificate(margin, gap + rounding, lam, W, method)


_EPS = float(np.finfo(float).eps)
_EPS_LD = float(np.finfo(np.longdouble).eps)


def _gamma(k: int, eps: float = _EPS) -> float:
    """Higham's gamma_k = k u / (1 - k u) with u = eps (a safe unit roundoff)."""
    return k * eps / (1 - k * eps)


def _slacks(A: np.ndarray, b: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """b - A d (computed in long double) and a bound on its error: far-off polytopes keep
    their width's digits."""
    ld = np.longdouble
    exact = b.astype(ld) - A.astype(ld) @ d.astype(ld)
    s = exact.astype(float)
    err = _gamma(A.shape[1] + 1, _EPS_LD) * (np.abs(b) + np.abs(A) @ np.abs(d)) + _EPS * np.abs(s)
    return s, err


def _reach(A: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Upper bounds on ||C a_i|| (C symmetric): norms computed in long double (a thin axis of
    a long ellipsoid cancels) plus their rounding error bound."""
    ld = np.longdouble
    n = A.shape[1]
    reach = np.sqrt(np.sum((A.astype(ld) @ C.astype(ld)) ** 2, axis=1)).astype(float)
    err = _gamma(n, _EPS_LD) * np.linalg.norm(np.abs(A) @ np.abs(C), axis=1)
    return reach * (1 + _gamma(n + 2, _EPS_LD) + _EPS) + err


def _fit(A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray):
    """(C, d) with C shrunk about d until every face provably holds; None if d is not inside.
    The shrink leaves room for the rounding of theta C (relative to |C| |a_i|, not C a_i)."""
    s, s_err = _slacks(A, b, d)
    room = s - s_err
    if np.any(room <= 0):
        return None
    for _ in range(3):
        reach = _reach(A, C)
        if np.all(reach <= room):
            return C, d
        spread = 2 * _EPS * np.linalg.norm(np.abs(A) @ np.abs(C), axis=1)
        theta = float(np.min((room - spread) / reach))
        if theta <= 0:
            return None
        C = C * theta
    return None


def _logdet(M: np.ndarray, M_err: np.ndarray) -> tuple[float, float]:
    """(log det M, bound on its error) for symmetric M (float or long double) known to within
    M_err entrywise; (-inf, inf) if M is not safely positive definite. Cholesky runs in long
    double (a 1e-8-thin sliver's C has condition 1e8); the bound uses the diagonally scaled
    matrix, as Cholesky's backward error is relative to sqrt(M_ii M_jj) (Higham, thm. 10.3)."""
    n = M.shape[0]
    R = np.array(M, dtype=np.longdouble)
    for j in range(n):                                 # in place: R's lower triangle
        pivot = R[j, j] - R[j, :j] @ R[j, :j]
        if not pivot > 0:
            return -math.inf, math.inf
        R[j, j] = np.sqrt(pivot)
        R[j + 1:, j] = (R[j + 1:, j] - R[j + 1:, :j] @ R[j, :j]) / R[j, j]
    logdet = 2.0 * float(np.sum(np.log(np.diag(R))))
    D = np.sqrt(np.diag(M).astype(float))
    DD = np.outer(D, D)
    delta = float(np.linalg.norm((M_err + _gamma(n + 1, _EPS_LD) * DD) / DD))
    low = float(np.linalg.eigvalsh((M / DD).astype(float))[0]) - _gamma(n * n)
    if low <= 2 * delta:
        return logdet, math.inf
    return logdet, n * delta / (low - delta) + _gamma(n + 2) * abs(logdet)
