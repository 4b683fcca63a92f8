"""Maximum-volume inscribed ellipsoid by a barrier method with Newton steps.

The second step of the IRIS loop (thesis 2.2.1 and 3.2.1; Deits & Tedrake 2014, eq. 6) is Boyd &
Vandenberghe's problem 8.4.2 (Convex Optimization, 2004): max log det B over symmetric B > 0 and
d with ||B a_i|| <= b_i - a_i^T d. We follow their barrier method (11.3.1): minimise
t (-log det B) - sum_i log((b_i - a_i^T d)^2 - ||B a_i||^2) by damped Newton steps (9.5.2) for
t = t0, mu t0, ... until the central-path gap 2 m / t is below the target; the last iterate
gives the dual point of the central path (11.2.2: the barrier's gradient divided by t).

Every Newton step is taken in the frame of the current ellipsoid, where it is the unit ball at
the origin (the problem is affine invariant: volume ratios do not change). So the Hessian stays
well conditioned however thin the polytope is, and a warm start from the previous IRIS ellipsoid
is just another frame. The caller certifies the answer (`ellipsoid.certify`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np


@dataclass(frozen=True)
class BarrierResult:
    """World factor L and centre shift of the last iterate {L u + f + shift}, its dual point
    (lam_i, W_i), one per row of A (`ellipsoid.certify` checks it), and the Newton steps taken."""
    L: np.ndarray
    shift: np.ndarray
    lam: np.ndarray
    W: np.ndarray
    steps: int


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
    L, shift, At, margin, nu, t, steps = _barrier(
        A, np.asarray(s, float), np.ascontiguousarray(L, dtype=float), E, EE, float(gap),
        float(mu), int(max_steps))
    lam, W = _dual(A, At, margin, nu, L, t)
    return BarrierResult(L, shift, lam, W, int(steps))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _barrier(A, s, L, E, EE, gap, mu, max_steps):
    """The barrier loop. The state is kept in the iterate's frame: unit rows a~_i = L^T a_i /
    nu_i and margins b~_i - 1 = (b_i - a_i^T d) / nu_i - 1, updated from each step's small
    quantities, so margins of 1e-12 (t ~ 1e12) stay accurate where a_i^T d cancels in world
    coordinates. Every step is a Newton step at B = I, d = 0 in that frame. Returns the
    iterate (L, shift), its frame (rows, margins, world reaches nu), t and the steps taken."""
    m, n = A.shape
    p = E.shape[0]
    L = L.copy()
    At = np.zeros((m, n))                               # frame rows L^T a_i / nu_i
    nu = np.zeros(m)                                    # world reaches ||L^T a_i||
    margin = np.zeros(m)
    for i in range(m):
        for j in range(n):
            for k in range(n):
                At[i, j] += A[i, k] * L[k, j]
            nu[i] += At[i, j] * At[i, j]
        nu[i] = np.sqrt(nu[i])
        for j in range(n):
            At[i, j] /= nu[i]
        margin[i] = (s[i] - nu[i]) / nu[i]
    shift = np.zeros(n)
    tr = np.zeros(p)
    for q in range(p):
        for j in range(n):
            tr[q] += E[q, j, j]
    c = np.empty((m, p))
    t_last = 2.0 * m / gap
    H, G = _system(At, margin, E, EE, c)
    t = _first_t(H, G, tr, t_last)
    steps = 0
    while True:
        final = t >= t_last
        centred, previous = False, np.inf
        while steps < max_steps:
            H, G = _system(At, margin, E, EE, c)
            for j in range(p):
                G[j] -= t * tr[j]
                H[j, j] += t
            step = _solve_spd(H, G)
            dec = 0.0
            for j in range(p + n):
                step[j] = -step[j]
                dec -= G[j] * step[j]
            if not np.isfinite(dec) or dec < 0:
                break
            # roughly centred (B&V 11.3.1: t then grows); or, in the last stage, centred to
            # rounding: the decrement is tiny or has stopped falling
            if dec <= (1e-20 if final else 0.1) or (final and dec < 1e-6 and dec > previous / 4):
                centred = True
                break
            previous = dec
            X = np.zeros((n, n))                         # the step: B = I + X, d
            for q in range(p):
                for j in range(n):
                    for k in range(n):
                        X[j, k] += step[q] * E[q, j, k]
            dd = step[p:]
            e, pq, qq = np.zeros(m), np.zeros(m), np.zeros(m)
            AX = np.zeros((m, n))
            for i in range(m):
                for j in range(n):
                    e[i] += At[i, j] * dd[j]
                    for k in range(n):
                        AX[i, j] += At[i, k] * X[k, j]
                    qq[i] += AX[i, j] * AX[i, j]
                for q in range(p):
                    pq[i] += c[i, q] * step[q]
            alpha = _line_search(t, X, margin, e, pq, qq, dec)
            steps += 1
            if alpha == 0.0:
                break
            LX = np.zeros((n, n))
            for j in range(n):
                for k in range(n):
                    shift[j] += alpha * L[j, k] * dd[k]
                    for l in range(n):
                        LX[j, l] += L[j, k] * X[k, l]
            for j in range(n):
                for l in range(n):
                    L[j, l] += alpha * LX[j, l]
            for i in range(m):
                r2 = 0.0
                for j in range(n):                       # (I + alpha X) a~_i
                    At[i, j] += alpha * AX[i, j]
                    r2 += At[i, j] * At[i, j]
                r = np.sqrt(r2)
                grow = alpha * (2.0 * pq[i] + alpha * qq[i]) / (1.0 + r)   # r - 1, no cancelling
                margin[i] = (margin[i] - alpha * e[i] - grow) / r
                for j in range(n):
                    At[i, j] /= r
                nu[i] *= r
        if not centred or final:
            break
        t = min(mu * t, t_last)
    return L, shift, At, margin, nu, t, steps


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _system(At, margin, E, EE, c):
    """Hessian and gradient of the barrier sum_i -log(b~_i^2 - ||B a~_i||^2) in (B, d) at
    B = I, d = 0, B in the basis E; fills c[i, q] = a~_i^T E_q a~_i."""
    m, n = At.shape
    p = E.shape[0]
    size = p + n
    H = np.zeros((size, size))
    G = np.zeros(size)
    N = np.zeros((n, n))
    z = np.empty(size)
    for i in range(m):
        g = margin[i] * (margin[i] + 2.0)               # b~^2 - ||a~||^2
        for q in range(p):
            v = 0.0
            for j in range(n):
                for k in range(n):
                    v += At[i, j] * E[q, j, k] * At[i, k]
            c[i, q] = v
            z[q] = v
        for j in range(n):
            z[p + j] = (1.0 + margin[i]) * At[i, j]
        w2, w4 = 2.0 / g, 4.0 / (g * g)
        for j in range(size):
            G[j] += w2 * z[j]
            for k in range(j + 1):
                H[j, k] += w4 * z[j] * z[k]
        for j in range(n):
            for k in range(n):
                N[j, k] += w2 * At[i, j] * At[i, k]
    for j in range(size):                               # H was filled below its diagonal
        for k in range(j):
            H[k, j] = H[j, k]
    for q in range(p * p):                              # tr(E_q E_r N)
        v = 0.0
        for jk in range(n * n):
            v += EE[q, jk] * N[jk // n, jk % n]
        H[q // p, q % p] += v
    for j in range(n):
        for k in range(n):
            H[p + j, p + k] -= N[j, k]
    return H, G


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _first_t(H, G, tr, t_last):
    """The t in [1, t_last] (on a grid of factors of 2) at which the start is best centred:
    least Newton decrement of t (-log det) + barrier (B&V 11.3.1, choice of t(0)); a warm start
    close to the optimum so skips the early stages."""
    p = tr.size
    best, best_t = np.inf, 1.0
    t = 1.0
    while t <= t_last:
        Ht = H.copy()
        Gt = G.copy()
        for j in range(p):
            Gt[j] -= t * tr[j]
            Ht[j, j] += t
        x = _solve_spd(Ht, Gt)
        dec = 0.0
        for j in range(Gt.size):
            dec += Gt[j] * x[j]
        if dec < best:
            best, best_t = dec, t
        t *= 2.0
    return min(best_t, t_last)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _line_search(t, X, margin, e, pq, q, dec):
    """Backtracking (B&V 9.2, slope 1/4, halving) on the barrier along the Newton step, with
    e = a~^T d, pq = a~^T X a~, q = ||X a~||^2; 0.0 if no step of at least 2^-60 decreases it
    while keeping I + alpha X > 0 and every face's cone strictly."""
    n = X.shape[0]
    B = np.empty((n, n))
    alpha = 1.0
    for _ in range(60):
        for j in range(n):
            for k in range(n):
                B[j, k] = alpha * X[j, k] + (1.0 if j == k else 0.0)
        ok, logdet = _logdet_spd(B)
        change = -t * logdet
        for i in range(margin.size):
            if not ok:
                break
            s, g = 1.0 + margin[i], margin[i] * (margin[i] + 2.0)
            gnew = g + alpha * (-2.0 * (s * e[i] + pq[i]) + alpha * (e[i] * e[i] - q[i]))
            ok = gnew > 0 and s - alpha * e[i] > 0
            change -= np.log(gnew / g)
        # a decrement below 1/20 puts the full step in the region of quadratic convergence
        # (self-concordance, B&V 9.6.4), where the change is below the rounding of t log det
        if ok and (change <= -0.25 * alpha * dec or (alpha == 1.0 and dec < 0.05)):
            return alpha
        alpha *= 0.5
    return 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _cholesky(M):
    """Lower Cholesky factor of a small symmetric M (loops: LAPACK's call costs more here);
    NaN on the diagonal if M is not positive definite."""
    n = M.shape[0]
    R = np.zeros((n, n))
    for j in range(n):
        pivot = M[j, j]
        for k in range(j):
            pivot -= R[j, k] * R[j, k]
        if not pivot > 0:
            R[j, j] = np.nan
            return R
        R[j, j] = np.sqrt(pivot)
        for i in range(j + 1, n):
            v = M[i, j]
            for k in range(j):
                v -= R[i, k] * R[j, k]
            R[i, j] = v / R[j, j]
    return R


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _logdet_spd(M):
    """(positive definite, log det M)."""
    R = _cholesky(M)
    total = 0.0
    for j in range(M.shape[0]):
        if not R[j, j] > 0:
            return False, 0.0
        total += 2.0 * np.log(R[j, j])
    return True, total


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _solve_spd(H, w):
    """H^-1 w by Cholesky of H scaled to a unit diagonal, plus 1e-13 I: faces far away in the
    frame leave d almost free, and this keeps H numerically definite (NaN if it is not)."""
    n = w.size
    D = np.empty(n)
    for j in range(n):
        D[j] = np.sqrt(H[j, j])
    M = np.empty((n, n))
    for j in range(n):
        for k in range(n):
            M[j, k] = H[j, k] / (D[j] * D[k])
        M[j, j] += 1e-13
    R = _cholesky(M)
    y = np.empty(n)
    for i in range(n):
        y[i] = w[i] / D[i]
        for k in range(i):
            y[i] -= R[i, k] * y[k]
        y[i] /= R[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        x[i] = y[i]
        for k in range(i + 1, n):
            x[i] -= R[k, i] * x[k]
        x[i] /= R[i, i]
    for i in range(n):
        x[i] /= D[i]
    return x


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
