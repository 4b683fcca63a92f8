"""Compiled inner loops (numba) of the per-node work on sparse rows: bound propagation rounds
and the root presolve built on them, interval row ranges, redundant rows, the Lagrangian dual
bound of a node, the check of a Farkas ray, a point's violations and the sum-of-squares cost.

Each replaces a few dozen whole-array numpy operations; on the controller's one-step MIQP (25
columns) those cost more in call overhead than in arithmetic (a tick went from 0.8 to 0.3 ms).
Rows are CSR arrays (:func:`csr_parts`); explicit zeros are skipped. Propagation and interval
ranges sum in the order the numpy versions did, so their results are bit-for-bit the same.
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
def dual_bound(y, p, const, indptr, indices, data, Q, Z, lb, ub, lo, hi, PQQ, PQQ_inv):
    """The Lagrangian dual function of a node (nodeqp module doc) at multipliers ``y`` -- the
    Q columns' bound multipliers, then the rows' -- minus a relative floating-point margin."""
    nq = Q.size
    m = lo.size
    r = p.copy()
    support = 0.0
    absum = 0.0
    for k in range(nq + m):
        v = y[k]
        if not np.isfinite(v):
            v = 0.0
        if k < nq:
            up_side, lo_side = ub[Q[k]], lb[Q[k]]
        else:
            up_side, lo_side = hi[k - nq], lo[k - nq]
        # sign-correct: a side without a finite bound takes no multiplier
        if v > 0 and np.isfinite(up_side):
            t = v * up_side
        elif v < 0 and np.isfinite(lo_side):
            t = v * lo_side
        else:
            v = 0.0
            t = 0.0
        support += t
        absum += abs(t)
        if k < nq:
            r[Q[k]] += v
        elif v != 0.0:
            i = k - nq
            for q in range(indptr[i], indptr[i + 1]):
                r[indices[q]] += data[q] * v
    box = 0.0
    for k in range(Z.size):
        j = Z[k]
        t = r[j] * lb[j] if r[j] > 0 else r[j] * ub[j]
        box += t
        absum += abs(t)
    value = const - support + box
    if nq:
        rq = np.empty(nq)
        for k in range(nq):
            rq[k] = r[Q[k]]
        xq = -(PQQ_inv @ rq)
        value += 0.5 * (xq @ (PQQ @ xq)) + rq @ xq
    if not np.isfinite(value):
        return -np.inf
    return value - 1e-10 * (1.0 + abs(const) + absum)


@_jit
def farkas_margin(indptr, indices, data, y, lo, hi, lb, ub):
    """For row multipliers ``y`` (sign-corrected: a side without a finite bound takes none),
    r = A' y; returns min over the box of r.x minus the rows' support sum_i y_i side_i, and the
    scale of both sums. A positive margin proves the rows and the box have no common point;
    -inf when the box minimum is unbounded."""
    n = lb.size
    r = np.zeros(n)
    support = 0.0
    scale = 0.0
    for i in range(lo.size):
        v = y[i]
        if v > 0 and np.isfinite(hi[i]):
            t = v * hi[i]
        elif v < 0 and np.isfinite(lo[i]):
            t = v * lo[i]
        else:
            continue
        support += t
        scale += abs(t)
        for q in range(indptr[i], indptr[i + 1]):
            r[indices[q]] += data[q] * v
    box = 0.0
    for j in range(n):
        if r[j] > 0:
            t = r[j] * lb[j]
        elif r[j] < 0:
            t = r[j] * ub[j]
        else:
            continue
        if not np.isfinite(t):
            return -np.inf, scale
        box += t
        scale += abs(t)
    return box - support, scale


@_jit
def live_rows_per_column(indptr, indices, data, lo, hi, lb, ub, tol):
    """How many rows through each column are not redundant over the box (interval range inside
    the sides, up to ``tol`` relative to the sides' size)."""
    m = indptr.size - 1
    c = np.zeros(m)
    row_lo, row_hi = interval_rows(indptr, indices, data, c, lb, ub)
    count = np.zeros(lb.size, dtype=np.int64)
    for i in range(m):
        scale = 1.0 + (abs(hi[i]) if np.isfinite(hi[i]) else 0.0) + \
            (abs(lo[i]) if np.isfinite(lo[i]) else 0.0)
        if row_lo[i] >= lo[i] - tol * scale and row_hi[i] <= hi[i] + tol * scale:
            continue
        for p in range(indptr[i], indptr[i + 1]):
            if data[p] != 0.0:
                count[indices[p]] += 1
    return count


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


@_jit
def node_values(lam, g_index, p, const, indptr, indices, data, Q, Z, lb, ub, lo, hi, PQQ,
                PQQ_inv, Fp, Fi, Fx, g, w, q, c0, x, x_out):
    """A node answer's numbers in one call: whether ``x`` is finite, its clip to the box into
    ``x_out``, the dual bound at ``lam`` (taken at ``g_index``) and the cost at the clipped
    point. Returns (finite, bound, cost)."""
    for j in range(x.size):
        if not np.isfinite(x[j]):
            return False, -np.inf, np.inf
        x_out[j] = min(max(x[j], lb[j]), ub[j])
    y = np.empty(g_index.size)
    for k in range(g_index.size):
        y[k] = lam[g_index[k]]
    bound = dual_bound(y, p, const, indptr, indices, data, Q, Z, lb, ub, lo, hi, PQQ, PQQ_inv)
    return True, bound, squares_cost(Fp, Fi, Fx, g, w, q, c0, x_out)


@_jit
def centred_cost(p, Z, eps, center, lb, ub, f):
    """The node QP's linear cost with the proximal term eps ||x_Z - c||^2 / 2 centred at the
    box's nearest point c to ``center``: f = p, then f_Z -= eps c_Z."""
    for j in range(p.size):
        f[j] = p[j]
    for k in range(Z.size):
        j = Z[k]
        f[j] -= eps * min(max(center[j], lb[j]), ub[j])


@_jit
def presolve_box(indptr, indices, data, lo, hi, lb, ub, integer, cost_free, rounds, tol):
    """The branch and bound's root presolve in one call: propagation rounds, then integer
    columns that are free of cost (``cost_free``) and whose every row is redundant over the box
    fixed at their lower bound. Returns (lb, ub, integers fixed by propagation, dead columns
    fixed, -1) or, when propagation proves the rows infeasible, (lb, ub, 0, 0, that column)."""
    lb2, ub2, crossed = propagate_rounds(indptr, indices, data, lo, hi, lb, ub, integer, rounds, tol)
    if crossed >= 0:
        return lb2, ub2, 0, 0, crossed
    live = live_rows_per_column(indptr, indices, data, lo, hi, lb2, ub2, tol)
    fixed = 0
    dead = 0
    for j in range(lb.size):
        if not integer[j]:
            continue
        if lb[j] < ub[j] and lb2[j] == ub2[j]:
            fixed += 1
        if lb2[j] < ub2[j] and live[j] == 0 and cost_free[j]:
            ub2[j] = lb2[j]  # each of its rows holds at any value
            dead += 1
    return lb2, ub2, fixed, dead, -1


@_jit
def fixed_column_shift(indptr, indices, data, indptr0, indices0, data0, lb, ub, shift, moved):
    """Rows A (CSR) against rows A0 of the same pattern that differ only in columns fixed by
    lb == ub: ``shift`` = (A - A0) x_fixed per row, so that lo <= A x <= hi is
    lo - shift <= A0 x <= hi - shift on the box, and ``moved`` (3 x nnz) the differing entries
    as (row, column, A0 - A). Returns their number, or -1 when the patterns differ or an entry
    differs in a column that is not fixed."""
    m = indptr.size - 1
    if indptr0.size != indptr.size or indices0.size != indices.size:
        return -1
    count = 0
    for i in range(m):
        if indptr[i + 1] != indptr0[i + 1]:
            return -1
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if indices0[p] != j:
                return -1
            d = data[p] - data0[p]
            if d != 0.0:
                if lb[j] != ub[j]:
                    return -1
                s += d * lb[j]
                moved[0, count] = i
                moved[1, count] = j
                moved[2, count] = -d
                count += 1
        shift[i] = s
    return count


@_jit
def move_multipliers(lam, n, moved, count):
    """Multipliers of the engine's rows A0 made stationary for the rows A on the fixed columns
    (:func:`fixed_column_shift`): lam_j += sum_i (A0 - A)_ij lam_(n + i) -- column j's bound
    multiplier takes up the coefficients the engine did not see."""
    out = lam.copy()
    for c in range(count):
        out[int(moved[1, c])] += moved[2, c] * lam[n + int(moved[0, c])]
    return out


@_jit
def verified_cost(indptr, indices, data, lo, hi, lb, ub, integer, Fp, Fi, Fx, g, w, q, c0, x, tol):
    """The cost of ``x`` when its worst violation of rows, box and integrality (:func:`violations`)
    is at most tol (1 + max |x_j|), else NaN."""
    rows, bounds, ints = violations(indptr, indices, data, lo, hi, lb, ub, integer, x)
    scale = 1.0
    for j in range(x.size):
        scale = max(scale, 1.0 + abs(x[j]))
    if not max(rows, bounds, ints) <= tol * scale:  # NaN in x fails too
        return np.nan
    return squares_cost(Fp, Fi, Fx, g, w, q, c0, x)


@_jit
def integral(x, ints, tol):
    """Whether every column ``ints`` of ``x`` is within ``tol`` of an integer."""
    for j in ints:
        if abs(x[j] - np.round(x[j])) > tol:
            return False
    return True
