"""Configuration-space obstacles in (x, y, yaw) for a rectangular footprint (thesis 2.2.1, 2.3,
Fig. 2-7): a foot on unsafe terrain cells, or the robot's bounding box against walls, so that a
narrow gap is only passable sideways.

For a yaw slice [t0, t1], the set of footprint positions colliding with a convex obstacle O is
contained in the prism (O (+) -S) x [t0, t1], where S is a convex polygon containing the
footprint swept over the slice: the corners rotated at sampled yaws and pushed out by
1 / cos(step / 2), so each arc between samples lies inside (a conservative approximation).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from .errors import GeometryError


def rectangle(length: float, width: float) -> np.ndarray:
    """Corners (4, 2) of a length x width rectangle centred at the origin (x along length)."""
    if not (length > 0 and width > 0):
        raise GeometryError(f"footprint sides must be positive, got {length} x {width}")
    return 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])


def swept_footprint(corners: np.ndarray, yaw_lower: float, yaw_upper: float,
                    samples: int = 4) -> np.ndarray:
    """Vertices of a convex polygon containing the footprint at every yaw in [lower, upper]."""
    yaws = np.linspace(yaw_lower, yaw_upper, samples + 1)
    step = (yaw_upper - yaw_lower) / samples
    c, s = np.cos(yaws), np.sin(yaws)
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)        # (k, 2, 2)
    pts = np.einsum("kij,vj->kvi", R, corners).reshape(-1, 2) / np.cos(step / 2)
    return pts[ConvexHull(pts).vertices]


def yaw_obstacles(obstacles_xy: list[np.ndarray], corners: np.ndarray, yaw_lower: float,
                  yaw_upper: float, slices: int) -> list[np.ndarray]:
    """Prisms (k, 3) in (x, y, yaw), one per obstacle per yaw slice (see module docstring)."""
    edges = np.linspace(yaw_lower, yaw_upper, slices + 1)
    out = []
    for t0, t1 in zip(edges[:-1], edges[1:]):
        S = swept_footprint(corners, t0, t1)
        for O in obstacles_xy:
            M = (np.asarray(O)[:, None, :] - S[None, :, :]).reshape(-1, 2)   # O (+) -S
            M = M[ConvexHull(M).vertices]
            out.append(np.vstack([np.c_[M, np.full(len(M), t0)], np.c_[M, np.full(len(M), t1)]]))
    return out
