"""Compiled inner loops (numba) of the branch and bound's per-node work: the Lagrangian dual
bound of a node (:mod:`.nodeqp`), the check of a Farkas ray, the root presolve, redundant rows,
fixed-column row shifts of a controller tick and the verified cost of a candidate incumbent.

Each replaces a few dozen whole-array numpy operations whose call overhead dominated small
node QPs (docs/tuning.md, "bnb kernels").
"""
from __future__ import annotations

import numba
import numpy as np

from ..kernels import interval_rows, propagate_rounds, squares_cost, violations

_jit = numba.njit(cache=True, nogil=True)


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
def box_multipliers(PQQ_inv, p, Q, lb, ub, sweeps, mu):
    """Multipliers ``mu`` of the Q columns' bounds only (rows none) that raise the dual
    function: coordinate ascent on the dual of ``min 0.5 x'P x + p'x`` over the Q box, from
    x = -P^-1 (p_Q + mu) (``sweeps`` passes; each coordinate step is exact for that coordinate,
    so the dual function never falls). Any ``mu`` gives a valid bound through
    :func:`dual_bound`; these make it the cost's minimum over the box when few coordinates
    are cut."""
    nq = Q.size
    x = np.empty(nq)
    for a in range(nq):
        mu[a] = 0.0
    for a in range(nq):
        s = 0.0
        for b in range(nq):
            s += PQQ_inv[a, b] * p[Q[b]]
        x[a] = -s
    for _ in range(sweeps):
        moved = False
        for a in range(nq):
            j = Q[a]
            d = PQQ_inv[a, a]
            if d <= 0.0:
                continue
            # mu_a for which x_a lands on the violated side, or relaxes towards 0 inside
            if x[a] > ub[j]:
                delta = (x[a] - ub[j]) / d
            elif x[a] < lb[j]:
                delta = (x[a] - lb[j]) / d
            elif mu[a] > 0.0:
                delta = max(-mu[a], (x[a] - ub[j]) / d)
            elif mu[a] < 0.0:
                delta = min(-mu[a], (x[a] - lb[j]) / d)
            else:
                continue
            if delta == 0.0:
                continue
            mu[a] += delta
            moved = True
            for b in range(nq):
                x[b] -= PQQ_inv[b, a] * delta
        if not moved:
            break


@_jit
def probe_ones(pp, pi, px, plo, phi, lb, ub, integer, rounds, tol, cols, p, const, indptr,
               indices, data, lo, hi, Q, Z, PQQ, PQQ_inv, sweeps, out):
    """For each column j of ``cols``: the box with x_j = 1, propagated ``rounds`` times over
    the rows (pp, pi, px, plo, phi), then bounded as ``NodeSolver.box_bound`` does (multipliers
    on the Q columns' bounds only, :func:`box_multipliers`, certified by :func:`dual_bound`);
    ``out[c]`` the bound, inf where propagation proves the side infeasible."""
    nq = Q.size
    mu = np.empty(nq)
    y = np.zeros(nq + lo.size)
    for c in range(cols.size):
        j = cols[c]
        l2 = lb.copy()
        u2 = ub.copy()
        l2[j] = 1.0
        l3, u3, crossed = propagate_rounds(pp, pi, px, plo, phi, l2, u2, integer, rounds, tol)
        if crossed >= 0:
            out[c] = np.inf
            continue
        box_multipliers(PQQ_inv, p, Q, l3, u3, sweeps, mu)
        for a in range(nq):
            y[a] = mu[a]
        out[c] = dual_bound(y, p, const, indptr, indices, data, Q, Z, l3, u3, lo, hi, PQQ, PQQ_inv)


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
def first_certifying_ray(indptr, indices, data, rays, count, lo, hi, lb, ub):
    """Index of the first of ``rays[:count]`` (row multipliers) whose :func:`farkas_margin`
    over the box exceeds 1e-9 (1 + scale), i.e. proves it infeasible; -1 when none does."""
    for k in range(count):
        slack, scale = farkas_margin(indptr, indices, data, rays[k], lo, hi, lb, ub)
        if slack > 1e-9 * (1.0 + scale):
            return k
    return -1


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
    box's nearest point c to ``center``: f = p, then f_Z -= eps c_Z (``eps``: one weight per
    Z column). Returns eps ||c_Z||^2 / 2, the term's constant (what the engine's objective
    0.5 x'(P + eps) x + f'x lacks of the cost plus the proximal term)."""
    for j in range(p.size):
        f[j] = p[j]
    half = 0.0
    for k in range(Z.size):
        j = Z[k]
        c = min(max(center[j], lb[j]), ub[j])
        f[j] -= eps[k] * c
        half += 0.5 * eps[k] * c * c
    return half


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
def verified_cost(indptr, indices, data, lo, hi, lb, ub, integer, Fp, Fi, Fx, g, w, q, c0, x, tol,
                  abs_tol):
    """The cost of ``x`` when its worst violation of rows, box and integrality (:func:`violations`)
    is at most tol (1 + max |x_j|) and at most ``abs_tol``, else NaN."""
    rows, bounds, ints = violations(indptr, indices, data, lo, hi, lb, ub, integer, x)
    scale = 1.0
    for j in range(x.size):
        scale = max(scale, 1.0 + abs(x[j]))
    if not max(rows, bounds, ints) <= min(tol * scale, abs_tol):  # NaN in x fails too
        return np.nan
    return squares_cost(Fp, Fi, Fx, g, w, q, c0, x)


@_jit
def integral(x, ints, tol):
    """Whether every column ``ints`` of ``x`` is within ``tol`` of an integer."""
    for j in ints:
        if abs(x[j] - np.round(x[j])) > tol:
            return False
    return True
