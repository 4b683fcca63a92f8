"""Closest point of a convex hull to the origin (Wolfe's minimum-norm-point algorithm, 1976).

This is the least-distance QP of the IRIS hyperplane step (Deits & Tedrake 2014, sec. 3.1):
min ||y||^2 over y in conv(points). Wolfe's method is an exact active-set method: it keeps an
affinely independent corral of points whose affine hull holds the current iterate.
"""
from __future__ import annotations

import numpy as np


def closest_point_to_origin(points: np.ndarray, tol: float = 1e-12, max_iter: int = 500
                            ) -> np.ndarray:
    """argmin ||y|| over conv(rows of `points`), to a relative optimality gap `tol`."""
    P = np.asarray(points, dtype=float)
    norms2 = np.einsum("ij,ij->i", P, P)
    scale = max(float(norms2.max()), 1e-300)
    S = [int(np.argmin(norms2))]
    lam = np.ones(1)
    x = P[S[0]].copy()
    for _ in range(max_iter):
        dots = P @ x
        j = int(np.argmin(dots))
        # optimality: x^T p >= x^T x for every point (Wolfe's stopping rule, relative form)
        if x @ x - dots[j] <= tol * scale or j in S:
            return x
        S.append(j)
        lam = np.append(lam, 0.0)
        while True:                                   # minor cycle
            Q = P[S]
            mu = _affine_min_norm(Q)
            if np.all(mu > 1e-14):
                lam = mu
                break
            dec = mu < lam
            theta = min(1.0, float(np.min(lam[dec] / (lam[dec] - mu[dec]))))
            lam = lam + theta * (mu - lam)
            keep = lam > 1e-14
            S = [s for s, k in zip(S, keep) if k]
            lam = lam[keep] / lam[keep].sum()
        x = lam @ P[S]
    return x


def _affine_min_norm(Q: np.ndarray) -> np.ndarray:
    """Weights mu (summing to 1) of the point of least norm in the affine hull of Q's rows."""
    k = Q.shape[0]
    K = np.empty((k + 1, k + 1))
    K[:k, :k] = Q @ Q.T
    K[:k, k] = K[k, :k] = 1.0
    K[k, k] = 0.0
    rhs = np.zeros(k + 1)
    rhs[k] = 1.0
    try:
        sol = np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:
        sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    return sol[:k]
