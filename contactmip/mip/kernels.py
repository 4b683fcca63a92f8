"""Compiled inner loops (numba) the model and every back-end share: row ranges by interval
arithmetic (the big-M of thesis eq. 5.7), activity-based bound propagation, a point's
violations and the sum-of-squares cost of :class:`~contactmip.mip.standard.StandardForm`.

Rows are CSR arrays (:func:`csr_parts`); explicit zeros are skipped. Propagation and interval
ranges sum in the order whole-array numpy would, so their results are reproducible bit for bit.
The branch and bound's own node kernels are in :mod:`contactmip.mip.bnb.kernels`.
"""
from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp

_jit = numba.njit(cache=True, nogil=True)


def csr_parts(A) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(indptr, indices, data) of ``A`` in CSR, as the kernels take them (no copy when ``A`` is
    CSR already: a controller tick passes its rows every call). The kernels skip explicit
    zeros."""
    if not sp.issparse(A) or A.format != "csr":
        A = sp.csr_array(A)
    return A.indptr, A.indices, np.ascontiguousarray(A.data, dtype=np.float64)


@_jit
def interval_rows(indptr, indices, data, c, lb, ub):
    """[lo, hi] of each row of ``A x + c`` over the box; -inf / inf where a term needs an
    infinite bound."""
    m = indptr.size - 1
    lo = np.empty(m)
    hi = np.empty(m)
    for i in range(m):
        s_lo = 0.0
        s_hi = 0.0
        inf_lo = False
        inf_hi = False
        for p in range(indptr[i], indptr[i + 1]):
            a = data[p]
            if a == 0.0:
                continue
            j = indices[p]
            x_lo = lb[j] if a > 0 else ub[j]
            x_hi = ub[j] if a > 0 else lb[j]
            if np.isfinite(x_lo):
                s_lo += a * x_lo
            else:
                inf_lo = True
            if np.isfinite(x_hi):
                s_hi += a * x_hi
            else:
                inf_hi = True
        lo[i] = -np.inf if inf_lo else s_lo + c[i]
        hi[i] = np.inf if inf_hi else s_hi + c[i]
    return lo, hi


@_jit
def propagate_rounds(indptr, indices, data, lo, hi, lb, ub, integer, rounds, tol):
    """Activity-based propagation, Jacobi style (every candidate of a round is computed from the
    box at its start). The box is ``B = [ub; -lb]`` so every bound is an upper bound: an entry's
    minimum contribution is ``-|a| B[k_min]``, its maximum ``|a| B[k_max]``; the row's upper side
    bounds ``B[k_max]``, its lower side ``B[k_min]``. Returns (lb, ub, -1) or, when a lower bound
    crosses an upper one, (lb, ub, that column). After the first round only rows over columns
    the round before moved are visited (the others would give the same candidates again, so
    the result is the same), and a side at infinity gives no candidate."""
    n = lb.size
    m = indptr.size - 1
    B = np.empty(2 * n)
    B[:n] = ub
    B[n:] = -lb
    Bn = B.copy()
    changed = np.ones(n, dtype=np.bool_)  # columns whose bounds moved in the last round
    for _ in range(rounds if indices.size else 0):
        Bn[:] = B
        for i in range(m):
            # a row none of whose columns moved gives last round's candidates again: skipped
            live = False
            for p in range(indptr[i], indptr[i + 1]):
                if changed[indices[p]]:
                    live = True
                    break
            if not live:
                continue
            # the row's min activity (sum of finite min terms, count of infinite ones), and max
            s_min = 0.0
            s_max = 0.0
            k_min_inf = 0
            k_max_inf = 0
            for p in range(indptr[i], indptr[i + 1]):
                a = data[p]
                if a == 0.0:
                    continue
                j = indices[p]
                x_min = B[n + j] if a > 0 else B[j]
                x_max = B[j] if a > 0 else B[n + j]
                if np.isfinite(x_min):
                    s_min += -abs(a) * x_min
                else:
                    k_min_inf += 1
                if np.isfinite(x_max):
                    s_max += abs(a) * x_max
                else:
                    k_max_inf += 1
            for p in range(indptr[i], indptr[i + 1]):
                a = data[p]
                if a == 0.0:
                    continue
                j = indices[p]
                inv = 1.0 / abs(a)
                k_lo = n + j if a > 0 else j  # B entry of the term's minimum
                k_hi = j if a > 0 else n + j
                # upper side: |a| B[k_hi] <= hi - (other terms' minimum)
                x = B[k_lo]
                own = np.isfinite(x)
                if hi[i] < np.inf and k_min_inf - (0 if own else 1) == 0:
                    C = -abs(a) * x if own else 0.0
                    cand = hi[i] * inv - inv * (s_min - C)
                    cand += tol * (1.0 + abs(cand))
                    if cand < Bn[k_hi]:
                        Bn[k_hi] = cand
                # lower side: |a| B[k_lo] <= (other terms' maximum) - lo
                x = B[k_hi]
                own = np.isfinite(x)
                if lo[i] > -np.inf and k_max_inf - (0 if own else 1) == 0:
                    C = abs(a) * x if own else 0.0
                    cand = -lo[i] * inv + inv * (s_max - C)
                    cand += tol * (1.0 + abs(cand))
                    if cand < Bn[k_lo]:
                        Bn[k_lo] = cand
        moved = False
        worst = 0
        crossed = False
        for j in range(n):
            if integer[j]:
                Bn[j] = np.floor(Bn[j] + 1e-6)
                Bn[n + j] = np.floor(Bn[n + j] + 1e-6)
            if Bn[j] + Bn[n + j] < -1e-7 * (1.0 + abs(Bn[j])):
                crossed = True
            if Bn[j] + Bn[n + j] < Bn[worst] + Bn[n + worst]:
                worst = j
        if crossed:
            return -Bn[n:], Bn[:n].copy(), worst
        for j in range(n):
            changed[j] = Bn[j] != B[j] or Bn[n + j] != B[n + j]
        for k in range(2 * n):
            old = min(B[k], 1e300)
            new = min(Bn[k], 1e300)
            if new < old - 1e-6 * (1.0 + abs(new)):
                moved = True
            B[k] = Bn[k]
        if not moved:
            break
    ub_out = B[:n].copy()
    lb_out = np.minimum(-B[n:], ub_out)
    return lb_out, ub_out, -1


@_jit
def violations(indptr, indices, data, lo, hi, lb, ub, integer, x):
    """Worst violation of the rows ``lo <= A x <= hi``, of the box and of integrality at ``x``
    (each at least 0; inf where ``x`` is NaN)."""
    rows = 0.0
    for i in range(indptr.size - 1):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += data[p] * x[indices[p]]
        rows = max(rows, lo[i] - s, s - hi[i]) if s == s else np.inf
    bounds = 0.0
    ints = 0.0
    for j in range(x.size):
        if x[j] != x[j]:
            return rows, np.inf, np.inf
        bounds = max(bounds, lb[j] - x[j], x[j] - ub[j])
        if integer[j]:
            ints = max(ints, abs(x[j] - np.round(x[j])))
    return rows, bounds, ints


@_jit
def squares_cost(indptr, indices, data, g, w, q, c0, x):
    """sum_k w_k (F_k x + g_k)^2 + q.x + c0, F in CSR (StandardForm's cost)."""
    total = c0
    for k in range(indptr.size - 1):
        r = g[k]
        for p in range(indptr[k], indptr[k + 1]):
            r += data[p] * x[indices[p]]
        total += w[k] * r * r
    for j in range(x.size):
        total += q[j] * x[j]
    return total
