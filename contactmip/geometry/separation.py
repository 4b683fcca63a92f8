"""Separating hyperplanes between an ellipsoid and convex obstacles (first step of the IRIS loop).

Thesis 2.2.1; Deits & Tedrake 2014, sec. 3.1, the way iris-distro does it: obstacle vertices are
mapped into the ellipsoid's frame y = C^-1 (x - d), where the ellipsoid is the unit ball;
obstacles are visited nearest first; for each one not yet excluded the closest point y* of its
hull gives the plane y*^T y = ||y*||^2. That point is the nearest vertex when every vertex lies
beyond the tangent plane there (no QP), else Wolfe's least-distance QP finds it. After each
plane, every remaining obstacle lying entirely beyond it is dropped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .closest_point import closest_point_to_origin
from .ellipsoid import Ellipsoid
from .errors import SeedInObstacleError


@dataclass(frozen=True)
class Hyperplanes:
    """Rows A x <= b (unit normals), one per obstacle that needed its own plane."""
    A: np.ndarray
    b: np.ndarray
    qps: int                    # least-distance QPs solved (the rest took the tangent plane)


def separating_hyperplanes(ellipsoid: Ellipsoid, vertices: np.ndarray, counts: np.ndarray,
                           margin: float = 0.0) -> Hyperplanes:
    """Planes excluding every obstacle of the padded (N, K, n) `vertices` tensor.

    Each plane touches its obstacle (offset = min over its vertices, so the separation is exact
    in floating point) and is pulled back by `margin` towards the ellipsoid: every obstacle lies
    at least `margin` beyond the region's side of some plane.
    """
    N, _, n = vertices.shape
    C_inv = np.linalg.inv(ellipsoid.C)
    Y = (vertices - ellipsoid.d) @ C_inv                 # C is symmetric, so is its inverse
    dist2 = np.einsum("okn,okn->ok", Y, Y)
    nearest = np.argmin(dist2, axis=1)
    live = np.argsort(dist2[np.arange(N), nearest], kind="stable")
    normals, offsets = [], []
    qps = 0
    while live.size:
        i = live[0]
        Yi = Y[i, :counts[i]]
        y = Yi[nearest[i]]
        yy = y @ y
        if np.min(Yi @ y) < yy:                          # tangent plane does not clear it: QP
            y = closest_point_to_origin(Yi)
            yy = y @ y
            qps += 1
        if yy <= 1e-24:
            raise SeedInObstacleError(f"the ellipsoid centre {ellipsoid.d} lies in an obstacle")
        a = C_inv @ y
        a /= np.linalg.norm(a)
        proj = (vertices[live] @ a).min(axis=1)
        touch = proj[0]
        beyond = proj >= touch
        live = live[~beyond]
        normals.append(a)
        offsets.append(touch - margin)
    A = np.array(normals).reshape(-1, n)
    return Hyperplanes(A=A, b=np.array(offsets), qps=qps)
