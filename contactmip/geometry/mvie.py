"""Maximum-volume inscribed ellipsoid by a barrier method with Newton steps.

The second step of the IRIS loop (thesis 2.2.1 and 3.2.1; Deits & Tedrake 2014, eq. 6) is Boyd &
Vandenberghe's problem 8.4.2 (Convex Optimization, 2004): max log det B over symmetric B > 0 and
d with ||B a_i|| <= b_i - a_i^T d. We follow their barrier method (11.3.1): minimise
t (-log det B) - sum_i log((b_i - a_i^T d)^2 - ||B a_i||^2) by damped Newton steps (9.5.2) for
t = t0, mu t0, ... until the central-path gap 2 m / t is below the target. The dual point of the
central path (11.2.2: the barrier's gradient divided by t) comes out of every step.

Every Newton step is taken in the frame of the current ellipsoid, where it is the unit ball at
the origin (the problem is affine invariant: volume ratios do not change). So the Hessian stays
well conditioned however thin the polytope is, and a warm start from the previous IRIS ellipsoid
costs nothing. The caller certifies the answer (`ellipsoid.certify`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np


@dataclass(frozen=True)
class BarrierResult:
    """World factor L and centre shift of the last iterate {L u + f + shift}, its dual point
    (lam_i, W_i), one per row of A (`ellipsoid.certify` checks it), t, Newton steps taken, and
    whether the last centering converged."""
    L: np.ndarray
    shift: np.ndarray
    lam: np.ndarray
    W: np.ndarray
    t: float
    steps: int
    centred: bool


@lru_cache(maxsize=8)
def _basis(n: int):
    """Orthonormal basis E_q of the symmetric n x n matrices (tr E_q E_r = delta_qr) and the
    products E_q E_r, flattened: tr(E_q E_r N) for the Hessian of sum_i ||X a_i||^2 / g_i."""
    rows, cols = np.triu_indices(n)
    p = rows.size
    E = np.zeros((p, n, n))
    w = np.where(rows == cols, 1.0, np.sqrt(0.5))
    E[np.arange(p), rows, cols] = w
    E[np.arange(p), cols, rows] = w
    return E, np.einsum("qab,rbc->qrac", E, E).reshape(p * p, n * n)


def barrier_mvie(A: np.ndarray, s: np.ndarray, L: np.ndarray, gap: float, mu: float = 50.0,
                 max_steps: int = 400) -> BarrierResult:
    """Barrier method for max log det over ellipsoids in {x : A (x - f) <= s}.

    A: unit rows; s: slacks b - A f of a reference point f (computed accurately by the caller);
    L: a factor whose ellipsoid {L u + f} lies strictly inside (||L^T a_i|| < s_i); gap: stop
    once 2 m / t is below it. Returns the last iterate and its dual point.
    """
    A = np.ascontiguousarray(A, dtype=float)
    E, EE = _basis(A.shape[1])
    L, shift, At, margin, nu, t, steps, centred = _barrier(
        A, np.asarray(s, float), np.ascontiguousarray(L, dtype=float), E, EE, float(gap),
        float(mu), int(max_steps))
    lam, W = _dual(A, At, margin, nu, L, t)
    return BarrierResult(L, shift, lam, W, t, int(steps), bool(centred))


@numba.njit(cache=True, nogil=True)
def _barrier(A, s, L, E, EE, gap, mu, max_steps):
    """The barrier loop. The state is kept in the iterate's frame: unit rows a~_i = L^T a_i /
    nu_i and margins b~_i - 1 = (b_i - a_i^T d) / nu_i - 1, updated from each step's small
    quantities, so margins of 1e-10 (t ~ 1e10) stay accurate where a_i^T d cancels in world
    coordinates. Every step is a Newton step at B = I, d = 0 in that frame."""
    m, n = A.shape
    p = E.shape[0]
    size = p + n
    AL = A @ L
    nu = np.sqrt(np.sum(AL * AL, axis=1))              # world reaches ||L^T a_i||
    At = AL / nu.reshape(m, 1)
    margin = (s - nu) / nu
    shift = np.zeros(n)
    tr = np.zeros(p)
    for q in range(p):
        tr[q] = np.trace(E[q])
    c = np.empty((m, p))
    t_last = 2.0 * m / gap
    t = min(max(1.0, m / 2.0), t_last)
    steps, centred = 0, False
    while True:
        final = t >= t_last
        centred, previous = False, np.inf
        while steps < max_steps:
            H = np.zeros((size, size))
            G = np.zeros(size)
            N = np.zeros((n, n))
            z = np.empty(size)
            for i in range(m):
                a = At[i]
                g = margin[i] * (margin[i] + 2.0)       # b~^2 - ||a~||^2
                for q in range(p):
                    c[i, q] = a @ E[q] @ a
                    z[q] = c[i, q]
                for j in range(n):
                    z[p + j] = (1.0 + margin[i]) * a[j]
                w2, w4 = 2.0 / g, 4.0 / (g * g)
                for j in range(size):
                    G[j] += w2 * z[j]
                    for k in range(size):
                        H[j, k] += w4 * z[j] * z[k]
                for j in range(n):
                    for k in range(n):
                        N[j, k] += w2 * a[j] * a[k]
            K = (EE @ N.ravel()).reshape(p, p)
            for j in range(p):
                G[j] -= t * tr[j]
                H[j, j] += t
                for k in range(p):
                    H[j, k] += K[j, k]
            for j in range(n):
                for k in range(n):
                    H[p + j, p + k] -= N[j, k]
            # faces far away in this frame leave d almost free: keep H numerically definite
            floor = 1e-13 * np.max(np.diag(H))
            for j in range(size):
                H[j, j] += floor
            step = -np.linalg.solve(H, G)
            dec = -(G @ step)
            if not np.isfinite(dec) or dec < 0:
                break
            # roughly centred (B&V 11.3.1: t then grows); or, in the last stage, centred to
            # rounding: the decrement is tiny or has stopped falling
            if dec <= (1e-20 if final else 0.1) or (final and dec < 1e-6 and dec > previous / 4):
                centred = True
                break
            previous = dec
            X = np.zeros((n, n))
            for q in range(p):
                X += step[q] * E[q]
            dd = np.ascontiguousarray(step[p:])
            e = At @ dd
            pq = c @ np.ascontiguousarray(step[:p])
            AX = At @ X
            qq = np.sum(AX * AX, axis=1)
            alpha = _line_search(t, np.linalg.eigvalsh(X), 1.0 + margin,
                                 margin * (margin + 2.0), e, pq, qq, dec)
            steps += 1
            if alpha == 0.0:
                centred = final and dec < 1e-6
                break
            shift = shift + L @ (alpha * dd)
            L = L + alpha * (L @ X)
            rows = At + alpha * AX                       # (I + alpha X) a~_i
            r = np.sqrt(np.sum(rows * rows, axis=1))
            grow = alpha * (2.0 * pq + alpha * qq) / (1.0 + r)   # r - 1, without cancellation
            margin = (margin - alpha * e - grow) / r
            At = rows / r.reshape(m, 1)
            nu = nu * r
        if not centred or final:
            break
        t = min(mu * t, t_last)
    return L, shift, At, margin, nu, t, steps, centred


@numba.njit(cache=True, nogil=True)
def _line_search(t, eig, s, g, e, pq, q, dec):
    """Backtracking (B&V 9.2, slope 1/4, halving) on the barrier along the Newton step, with
    eig = eigenvalues of X, e = a~^T d, pq = a~^T X a~, q = ||X a~||^2; 0.0 if no step of at
    least 2^-60 decreases it."""
    alpha = 1.0
    for k in range(eig.size):                          # stay where I + alpha X > 0
        if eig[k] < 0:
            alpha = min(alpha, 0.99 / -eig[k])
    lin, quad = -2.0 * (s * e + pq), e * e - q
    for _ in range(60):
        ok = True
        change = 0.0
        for k in range(eig.size):
            change -= t * np.log1p(alpha * eig[k])
        for i in range(s.size):
            gnew = g[i] + alpha * (lin[i] + alpha * quad[i])
            if gnew <= 0 or s[i] - alpha * e[i] <= 0:
                ok = False
                break
            change -= np.log(gnew / g[i])
        if ok and change <= -0.25 * alpha * dec:
            return alpha
        alpha *= 0.5
    return 0.0


def _dual(A, At, margin, nu, L, t):
    """The central-path dual point at the iterate (frame rows At, margins, world reaches nu): in
    the frame lam~_i = 2 b~_i / (t g_i), w~_i = 2 a~_i / (t g_i); mapped to the rows of A by the
    polar factor R of L = C R (C symmetric): lam_i = lam~_i / nu_i, W_i = R w~_i / nu_i. Each
    pair is then scaled by kappa_i ~ 1 so that A^T lam = 0 to rounding: off the central path
    that residual would cost its first order in the bound, the scaling only its second."""
    g = margin * (margin + 2.0)
    U, _, Vt = np.linalg.svd(L)
    k = 2.0 / (t * g * nu)
    lam, W = k * (1.0 + margin), (At @ (U @ Vt).T) * k[:, None]
    kappa = np.ones_like(lam)
    for _ in range(2):                                 # least norm, then once refined
        M = A.T * (kappa * lam)
        try:
            kappa = kappa + np.linalg.lstsq(M, -(M @ np.ones_like(lam)), rcond=None)[0] * kappa
        except np.linalg.LinAlgError:
            break
    kappa = np.maximum(kappa, 0.0)
    return kappa * lam, W * kappa[:, None]
