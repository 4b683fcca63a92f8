"""Piecewise-linear sin and cos (thesis 2.2.2, eqs. 2.7-2.8, Fig. 2-3) and the check that the
approximate reachable set never exceeds the exact one at any yaw (Fig. 2-5).

Tangent lines at multiples of pi/2, as in Drake's ``footstepMISOCP``: cos sectors are bounded by
``k pi +- (pi/2 - 1)``, sin sectors by ``k pi +- 1``, for k from ``floor(yaw0/pi - 1)`` to
``ceil(yaw0/pi + 1)``; for yaw0 = 0 that is 5 segments of each over [-pi, pi].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactmip.outcome import Check

from .robot import RobotParams


@dataclass(frozen=True)
class Sectors:
    """Segments ``lo[l] <= yaw <= hi[l]`` with lines ``value = slope[l] yaw + icept[l]``."""

    lo: np.ndarray
    hi: np.ndarray
    slope: np.ndarray
    icept: np.ndarray

    @property
    def size(self) -> int:
        return self.lo.size

    def admissible(self, lo: float, hi: float) -> np.ndarray:
        """Mask of the segments meeting the yaw interval [lo, hi]."""
        return (self.hi >= lo) & (self.lo <= hi)

    def containing(self, yaw: float, tol: float = 1e-9) -> np.ndarray:
        return np.flatnonzero((self.lo - tol <= yaw) & (yaw <= self.hi + tol))

    def values(self, yaw: float) -> np.ndarray:
        """Every value the approximation can take at ``yaw`` (one per segment containing it)."""
        idx = self.containing(yaw)
        return self.slope[idx] * yaw + self.icept[idx]

    def range_over(self, lo: float, hi: float) -> tuple[float, float]:
        """Range of the approximation over yaw in [lo, hi]."""
        vals = []
        for l in np.flatnonzero(self.admissible(lo, hi)):
            a, b = max(lo, self.lo[l]), min(hi, self.hi[l])
            vals += [self.slope[l] * a + self.icept[l], self.slope[l] * b + self.icept[l]]
        return float(min(vals)), float(max(vals))

    @property
    def min_width(self) -> float:
        return float(np.min(self.hi - self.lo))


def _tangent_sectors(yaw0: float, half_width: float, fn, dfn) -> Sectors:
    ks = np.arange(np.floor(yaw0 / np.pi - 1), np.ceil(yaw0 / np.pi + 1) + 1) * np.pi
    bounds = np.sort(np.concatenate([ks - half_width, ks + half_width]))
    lo, hi = bounds[:-1], bounds[1:]
    mid = 0.5 * (lo + hi)
    slope = dfn(mid)
    return Sectors(lo, hi, slope, fn(mid) - slope * mid)


def yaw_range(yaw0: float) -> tuple[float, float]:
    """The yaw bounds of footstepMISOCP: [pi floor(yaw0/pi - 1), pi ceil(yaw0/pi + 1)]."""
    return float(np.pi * np.floor(yaw0 / np.pi - 1)), float(np.pi * np.ceil(yaw0 / np.pi + 1))


def cos_sectors(yaw0: float = 0.0) -> Sectors:
    return _tangent_sectors(yaw0, np.pi / 2 - 1, np.cos, lambda t: -np.sin(t))


def sin_sectors(yaw0: float = 0.0) -> Sectors:
    return _tangent_sectors(yaw0, 1.0, np.sin, np.cos)


@dataclass(frozen=True)
class SharedSectors:
    """One segment set for both functions: the common refinement of the sin and cos sectors.

    Equivalent to separate sin and cos binaries (the feasible (yaw, s, c) sets are equal: every
    non-empty intersection of a sin and a cos segment is one refined segment) with one
    exactly-one group per step instead of two plus linking rows.
    """

    sin: Sectors
    cos: Sectors

    @classmethod
    def build(cls, yaw0: float = 0.0) -> "SharedSectors":
        s, c = sin_sectors(yaw0), cos_sectors(yaw0)
        lo_all, hi_all = max(s.lo[0], c.lo[0]), min(s.hi[-1], c.hi[-1])
        pts = np.unique(np.concatenate([s.lo, s.hi, c.lo, c.hi]))
        pts = pts[(pts >= lo_all) & (pts <= hi_all)]
        lo, hi = pts[:-1], pts[1:]
        mid = 0.5 * (lo + hi)
        si = np.searchsorted(s.hi, mid)
        ci = np.searchsorted(c.hi, mid)
        return cls(Sectors(lo, hi, s.slope[si], s.icept[si]), Sectors(lo, hi, c.slope[ci], c.icept[ci]))


def approx_cos_sin(yaw: float, yaw0: float = 0.0) -> list[tuple[float, float]]:
    """Every (c, s) pair the formulation admits at ``yaw`` (more than one on a boundary)."""
    cs = cos_sectors(yaw0).values(yaw)
    ss = sin_sectors(yaw0).values(yaw)
    return [(float(c), float(s)) for c in cs for s in ss]


def disc_intersection_boundary(centres: np.ndarray, radii: np.ndarray, n: int) -> np.ndarray:
    """Points on the boundary of the intersection of discs (dense arcs plus pairwise corners)."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    unit = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    pts = [c + r * unit for c, r in zip(centres, radii)]
    for i in range(len(radii)):
        for k in range(i + 1, len(radii)):
            d = centres[k] - centres[i]
            dist = np.linalg.norm(d)
            if dist < 1e-12 or dist > radii[i] + radii[k] or dist < abs(radii[i] - radii[k]):
                continue
            a = (radii[i] ** 2 - radii[k] ** 2 + dist ** 2) / (2 * dist)
            h = np.sqrt(max(radii[i] ** 2 - a ** 2, 0.0))
            base = centres[i] + a * d / dist
            perp = np.array([-d[1], d[0]]) / dist
            pts.append(np.array([base + h * perp, base - h * perp]))
    P = np.concatenate(pts)
    inside = np.all(np.linalg.norm(P[:, None, :] - centres[None], axis=2) <= radii + 1e-12, axis=1)
    return P[inside]


def check_reachability_approximation(robot: RobotParams, n_yaw: int = 721, n_arc: int = 720,
                                     yaw0: float = 0.0, tol: float = 1e-9) -> Check:
    """Is the approximate reachable set (eqs. 2.5-2.6) inside the exact one (2.3-2.4) at every yaw?

    For each yaw on a grid over the sector range (plus every breakpoint) and each (c, s) the
    sectors admit there, the approximate set is an intersection of discs centred at R~ p_i;
    the exact distance ``||x - R p_i|| - d_i`` is convex, so its maximum over that convex set is
    on its boundary, which is sampled densely (arcs and corners). The Check's ``value`` is the
    worst excess (m) over every yaw, its ``limit`` ``tol``; above it the approximation is unsafe.
    """
    lo, hi = yaw_range(yaw0)
    s_tab, c_tab = sin_sectors(yaw0), cos_sectors(yaw0)
    grid = np.unique(np.concatenate([np.linspace(lo, hi, n_yaw), s_tab.lo, s_tab.hi, c_tab.lo,
                                     c_tab.hi]))
    grid = grid[(grid >= lo) & (grid <= hi)]
    worst, worst_yaw = -np.inf, float(grid[0])
    P = robot.stance_circles("right")
    radii = np.asarray(robot.radii, dtype=float)
    for yaw in grid:
        exact = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        exact_centres = P @ exact.T
        for c, s in approx_cos_sin(yaw, yaw0):
            R = np.array([[c, -s], [s, c]])
            B = disc_intersection_boundary(P @ R.T, radii, n_arc)
            if not B.size:
                continue
            excess = np.max(np.linalg.norm(B[:, None, :] - exact_centres[None], axis=2) - radii)
            if excess > worst:
                worst, worst_yaw = float(excess), float(yaw)
    return Check("approximation", bool(worst <= tol), float(worst), tol,
                 f"worst at yaw {worst_yaw:.4f} rad of {grid.size} yaws")
