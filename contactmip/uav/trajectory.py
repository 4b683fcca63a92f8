"""Piecewise polynomial trajectories, the planner's result, and its exact verification
(thesis 3.1.2: safe for all time, not at samples).

Each piece j lives on t in [0, 1] and is executed over ``durations[j]`` seconds, so physical
derivatives are d^s x / dtau^s = P_j^(s)(t) / dt_j^s (thesis 3.2.2, last paragraph).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as npoly

from ..geometry import Polytope
from ..outcome import Check, Outcome, Report
from .basis import Basis, power_derivative
from .errors import UAVError


@dataclass
class BoundaryConditions:
    """Start and goal position, velocity and acceleration (physical units; eq. 3.21)."""

    start: np.ndarray
    goal: np.ndarray
    start_velocity: np.ndarray | None = None
    start_acceleration: np.ndarray | None = None
    goal_velocity: np.ndarray | None = None
    goal_acceleration: np.ndarray | None = None

    def __post_init__(self):
        try:
            self.start = np.asarray(self.start, dtype=float).reshape(-1)
            self.goal = np.asarray(self.goal, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise UAVError(f"start and goal must be points (lists of numbers), got "
                           f"{self.start!r} and {self.goal!r}"[:160]) from None
        n = self.start.size
        if self.goal.size != n or n not in (1, 2, 3):
            raise UAVError(f"start has {n} coordinates and goal {self.goal.size}; both must be "
                           f"1-, 2- or 3-D and agree")
        for name in ("start_velocity", "start_acceleration", "goal_velocity", "goal_acceleration"):
            v = getattr(self, name)
            try:
                v = np.zeros(n) if v is None else np.asarray(v, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                v = np.full(1, np.nan)
            if v.size != n or not np.isfinite(v).all():
                raise UAVError(f"{name} must be {n} finite numbers")
            setattr(self, name, v)
        if not (np.isfinite(self.start).all() and np.isfinite(self.goal).all()):
            raise UAVError("start and goal must be finite")

    @property
    def dim(self) -> int:
        return self.start.size

    def start_derivatives(self) -> list[np.ndarray]:
        return [self.start, self.start_velocity, self.start_acceleration]

    def goal_derivatives(self) -> list[np.ndarray]:
        return [self.goal, self.goal_velocity, self.goal_acceleration]


@dataclass
class PiecewisePolynomial:
    """Pieces with basis coefficients (N, d+1, n) on t in [0, 1], each lasting durations[j] s."""

    basis: Basis
    coefficients: np.ndarray
    durations: np.ndarray

    def __post_init__(self):
        self.coefficients = np.asarray(self.coefficients, dtype=float)
        self.durations = np.broadcast_to(np.asarray(self.durations, dtype=float),
                                         (self.coefficients.shape[0],)).copy()
        if self.coefficients.ndim != 3 or self.coefficients.shape[1] != self.basis.size:
            raise UAVError(f"coefficients must be (pieces, {self.basis.size}, dim), got "
                           f"{self.coefficients.shape}")
        if (self.durations <= 0).any():
            raise UAVError("piece durations must be positive")

    @property
    def n_pieces(self) -> int:
        return self.coefficients.shape[0]

    @property
    def dim(self) -> int:
        return self.coefficients.shape[2]

    @property
    def degree(self) -> int:
        return self.basis.degree

    @property
    def power(self) -> np.ndarray:
        """Power coefficients (N, d+1, n) in the normalised time t of each piece."""
        return self.basis.to_power(self.coefficients)

    @property
    def breaks(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    @property
    def duration(self) -> float:
        return float(self.durations.sum())

    def __call__(self, tau, derivative: int = 0) -> np.ndarray:
        """Values (len(tau), n) of the derivative-th physical time derivative at times tau."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        br = self.breaks
        j = np.clip(np.searchsorted(br, tau, side="right") - 1, 0, self.n_pieces - 1)
        t = (tau - br[j]) / self.durations[j]
        p = power_derivative(self.power, derivative)        # (N, d+1, n)
        V = np.vander(t, self.degree + 1, increasing=True)   # (T, d+1)
        return np.einsum("ti,tin->tn", V, p[j]) / self.durations[j, None] ** derivative

    def end_derivatives(self, order: int) -> tuple[np.ndarray, np.ndarray]:
        """(N, n) physical derivative of each piece at its start and at its end."""
        p = power_derivative(self.power, order)
        scale = self.durations[:, None] ** order
        return p[:, 0, :] / scale, p.sum(axis=1) / scale

    def sample(self, per_piece: int = 50) -> tuple[np.ndarray, np.ndarray]:
        tau = np.concatenate([b + np.linspace(0, d, per_piece, endpoint=False)
                              for b, d in zip(self.breaks[:-1], self.durations)] + [[self.duration]])
        return tau, self(tau)


def face_maxima(p: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """max over t in [0, 1] of a_l' P(t) - b_l for one piece (power coefficients p (d+1, n)),
    exactly: see ``face_extrema``."""
    return face_extrema(p, A, b)[0]


def face_extrema(p: np.ndarray, A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max over t in [0, 1] of a_l' P(t) - b_l, the t where it is reached) per face l, exactly
    (``polynomial_maxima``). ``p``: power coefficients (d+1, n) of one piece, or (k, d+1, n)
    of k pieces (results (k, m))."""
    p = np.asarray(p, dtype=float)
    P = p if p.ndim == 3 else p[None]
    f = np.einsum("kin,mn->ikm", P, A).reshape(P.shape[1], -1)   # a_l' P_k(t), (k, l) columns
    f[0] -= np.tile(b, P.shape[0])
    out, where = polynomial_maxima(f)
    if p.ndim == 3:
        return out.reshape(P.shape[0], -1), where.reshape(P.shape[0], -1)
    return out, where


def polynomial_maxima(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max over t in [0, 1], the t where it is reached) of each column of power coefficients
    f (d+1, m), exactly: at the endpoints and the roots of the derivative in (0, 1). Every
    candidate is clipped into [0, 1] and real parts of complex roots are tried: extra points in
    [0, 1] can only confirm the maximum, and a real root that rounding made slightly complex is
    not lost. Degree <= 3 (a derivative of degree <= 2) takes the roots in closed form, all at
    once."""
    if f.shape[0] <= 4:
        t = derivative_root_candidates(f)
        v = sum(f[k] * t ** k for k in range(f.shape[0]))        # (candidates, columns)
        k = np.argmax(v, axis=0)
        cols = np.arange(f.shape[1])
        return v[k, cols], t[k, cols]
    out, where = np.empty(f.shape[1]), np.empty(f.shape[1])
    for l in range(f.shape[1]):
        dc = npoly.polyder(f[:, l])
        dc[np.abs(dc) <= 1e-14 * max(np.abs(dc).max(initial=0.0), 1e-300)] = 0.0
        dc = np.trim_zeros(dc, "b")
        roots = npoly.polyroots(dc) if dc.size > 1 else np.zeros(0)
        real = roots.real
        t = np.concatenate([[0.0, 1.0], real[(real > 0.0) & (real < 1.0)]])
        v = npoly.polyval(t, f[:, l])
        j = int(np.argmax(v))
        out[l], where[l] = v[j], t[j]
    return out, where


def derivative_root_candidates(f: np.ndarray) -> np.ndarray:
    """(5, m) times in [0, 1] for polynomials of degree <= 3 (power coefficients f, (d+1, m)):
    0, 1, the derivative's two roots (stable quadratic formula; real part when complex) and its
    linear root (for a vanishing leading coefficient). Undefined candidates become 0."""
    g = np.zeros((3, f.shape[1]))
    for k in range(1, f.shape[0]):
        g[k - 1] = k * f[k]            # derivative alpha + beta t + gamma t^2
    alpha, beta, gamma = g
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = beta ** 2 - 4 * alpha * gamma
        q = -0.5 * (beta + np.where(beta >= 0, 1.0, -1.0) * np.sqrt(np.maximum(disc, 0.0)))
        q = np.where(disc < 0, -0.5 * beta, q)        # complex pair: real part -beta / 2 gamma
        t = np.vstack([np.zeros_like(alpha), np.ones_like(alpha), q / gamma,
                       np.where(disc < 0, q / gamma, alpha / q), -alpha / beta])
    return np.clip(np.nan_to_num(t, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)


def continuity_residuals(traj: PiecewisePolynomial, orders: int) -> float:
    """Worst jump of the physical derivatives 0..orders between consecutive pieces."""
    worst = 0.0
    for s in range(orders + 1):
        start, end = traj.end_derivatives(s)
        if traj.n_pieces > 1:
            worst = max(worst, float(np.abs(end[:-1] - start[1:]).max()))
    return worst


def boundary_residuals(traj: PiecewisePolynomial, bc: BoundaryConditions, orders: int) -> float:
    worst = 0.0
    for s in range(orders + 1):
        start, end = traj.end_derivatives(s)
        worst = max(worst, float(np.abs(start[0] - bc.start_derivatives()[s]).max()),
                    float(np.abs(end[-1] - bc.goal_derivatives()[s]).max()))
    return worst


@dataclass(kw_only=True)
class UAVResult(Outcome):
    """A planned trajectory with its region sequence and the solver's account.

    ``regions`` are the safe polytopes as used (robot radius already subtracted from b);
    ``assignment[j]`` is the region of piece j (-1 in the obstacle-face formulation, where
    ``obstacles`` holds the grown obstacles, ``domain`` the shrunk bounds and ``faces[o, j]`` the
    face of obstacle o that piece j lies beyond). ``settings``: what was asked (back-end,
    method, gap, limits); ``stats``: what the run measured.
    """

    trajectory: PiecewisePolynomial | None
    assignment: np.ndarray
    regions: list[Polytope]
    boundary: BoundaryConditions
    continuity: int
    formulation: str = "regions"
    obstacles: list[Polytope] = field(default_factory=list)
    domain: Polytope | None = None
    faces: np.ndarray | None = None
    settings: dict = field(default_factory=dict)

    @property
    def region_sequence(self) -> list[int]:
        """Regions visited in order, consecutive repeats merged."""
        seq = [int(r) for r in self.assignment]
        return [r for i, r in enumerate(seq) if i == 0 or r != seq[i - 1]]

    def verify(self, tol: float = 1e-6) -> Report:
        """Exact safety, continuity and boundary check of the returned trajectory.

        One Check per piece (``"piece j"``): its worst face violation over t in [0, 1], the
        detail naming the face. Regions: every face of the piece's region, the maximum found
        from the roots of the face polynomial's derivative. Obstacle faces: the piece must lie
        wholly beyond some face of every (grown) obstacle, and inside the (shrunk) domain; which
        face is found here, not read from the solver's binaries. Then ``continuity`` and
        ``boundary``: the worst residuals, against ``tol`` times the largest coefficient.
        """
        traj = self.trajectory
        if traj is None:
            raise UAVError(f"no trajectory to verify (status {self.status}): {self.message}")
        p = traj.power
        checks = []
        for j in range(traj.n_pieces):
            if self.formulation == "regions":
                P = self.regions[int(self.assignment[j])]
                v = face_maxima(p[j], P.A, P.b)
                worst = v.max()
                label = f"region {int(self.assignment[j])}, face {int(v.argmax())}"
            else:
                v = face_maxima(p[j], self.domain.A, self.domain.b)
                worst, label = v.max(), f"domain face {int(v.argmax())}"
                for o, ob in enumerate(self.obstacles):   # beyond face f: max_t (b - a'P) <= 0
                    best = face_maxima(p[j], -ob.A, -ob.b).min()
                    if best > worst:
                        worst, label = best, f"obstacle {o}"
            checks.append(Check(f"piece {j}", bool(worst <= tol), float(worst), tol, label))
        cont = continuity_residuals(traj, self.continuity)
        bnd = boundary_residuals(traj, self.boundary, min(self.continuity, 2))
        scale = max(1.0, float(np.abs(p).max()))
        checks.append(Check("continuity", bool(cont <= tol * scale), cont, tol * scale,
                            f"derivatives 0..{self.continuity} between pieces"))
        checks.append(Check("boundary", bool(bnd <= tol * scale), bnd, tol * scale,
                            f"derivatives 0..{min(self.continuity, 2)} at start and goal"))
        return Report(tuple(checks), subject=f"{self.formulation} trajectory")

    def summary(self) -> dict:
        return {"formulation": self.formulation, **super().summary(),
                "regions": self.region_sequence, "assignment": self.assignment.tolist()}
