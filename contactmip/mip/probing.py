"""Probing on binaries and big-M coefficient tightening of a compiled model (issue 22).

:func:`probe` fixes each free binary to 0 and to 1 in turn and propagates the rows
(:class:`~contactmip.mip.tighten.Propagator`) from the current box: a side that propagation
proves infeasible fixes the binary to the other side; when both sides are feasible, every
column's bounds become the hull of its two propagated boxes (any feasible point has the binary
at 0 or at 1, so it lies in one of the two). :func:`tighten_coefficients` then re-derives the M
of every row with one binary from the tightened box (thesis 5.3.2: M is the range of the
expression over the bounds), which leaves the rows' integer points unchanged. Rounds alternate
the two until nothing moves.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from .kernels import interval_rows
from .standard import StandardForm
from .tighten import InfeasibleBounds, Propagator


@dataclass
class Probed:
    """The tightened model and what probing did."""

    std: StandardForm
    fixed: int  # binaries fixed by probing (not by the first propagation)
    tightened: int  # continuous columns whose bounds moved
    coefficients: int  # big-M coefficients made smaller
    probes: int  # propagations run
    time: float


def _binaries(std: StandardForm) -> np.ndarray:
    return np.flatnonzero(std.integer & (std.lb >= 0) & (std.ub <= 1))


def tighten_coefficients(A: sp.csr_array, lo, hi, lb, ub, binaries, integer,
                         margin: float = 1e-9):
    """Rows ``a.x + c z <= d`` (one finite side, ``z`` the only binary of the row) with ``c``
    and ``d`` made as small as the box allows: with ``U = max a.x`` over the box, ``c > 0`` and
    ``U < d`` give ``c - (d - U), U``; ``c < 0`` and ``U < d - c`` give ``c = d - U`` (both
    keep the row at ``z = 0`` and ``z = 1`` on the box). ``>=`` rows are negated first; rows
    with another integer column are left alone. Returns (A, lo, hi, count)."""
    A = sp.csr_array(A, copy=True)
    lo, hi = np.array(lo, float), np.array(hi, float)
    isbin = np.zeros(lb.size, bool)
    isbin[binaries] = True
    count = 0
    for i in range(A.shape[0]):
        one_sided = np.isfinite(hi[i]) != np.isfinite(lo[i])
        if not one_sided:
            continue
        s, e = A.indptr[i], A.indptr[i + 1]
        cols, vals = A.indices[s:e], A.data[s:e]
        zb = np.flatnonzero(isbin[cols] & (vals != 0))
        if zb.size != 1 or np.count_nonzero(integer[cols] & (vals != 0)) != 1:
            continue
        sign = 1.0 if np.isfinite(hi[i]) else -1.0
        d = sign * (hi[i] if sign > 0 else lo[i])
        p = zb[0]
        c = sign * vals[p]
        rest = np.ones(cols.size, bool)
        rest[p] = False
        a = sign * vals[rest]
        xl, xu = lb[cols[rest]], ub[cols[rest]]
        U = float(np.sum(np.where(a > 0, a * xu, a * xl)))
        if not np.isfinite(U):
            continue
        U += margin * (1 + abs(U))
        if c > 0 and U < d:
            c, d = c - (d - U), U
        elif c < 0 and U < d - c:
            c = min(d - U, 0.0)
        else:
            continue
        A.data[s + p] = sign * c
        if sign > 0:
            hi[i] = d
        else:
            lo[i] = -d
        count += 1
    A.eliminate_zeros()
    return A, lo, hi, count


def probe(std: StandardForm, rounds: int = 3, prop_rounds: int = 20,
          binaries: np.ndarray | None = None) -> Probed:
    """Probing and coefficient tightening (module doc), ``rounds`` times or until nothing
    moves; raises :class:`~contactmip.mip.tighten.InfeasibleBounds` when both sides of a
    binary are infeasible. ``binaries``: the columns to probe (default every free binary)."""
    t0 = time.perf_counter()
    integer = np.asarray(std.integer, bool)
    bins = _binaries(std) if binaries is None else np.asarray(binaries, int)
    A, lo, hi = std.A, std.lo, std.hi
    prop = Propagator(A, lo, hi)
    lb, ub = prop(std.lb.copy(), std.ub.copy(), integer, rounds=prop_rounds)
    lb1, ub1 = lb.copy(), ub.copy()
    fixed = coefs = probes = 0
    for _ in range(rounds):
        moved = False
        for j in bins:
            if lb[j] == ub[j]:
                continue
            boxes = []
            for v in (0.0, 1.0):
                tl, tu = lb.copy(), ub.copy()
                tl[j] = tu[j] = v
                probes += 1
                try:
                    boxes.append(prop(tl, tu, integer, rounds=prop_rounds))
                except InfeasibleBounds:
                    boxes.append(None)
            if boxes[0] is None and boxes[1] is None:
                raise InfeasibleBounds(f"probing: column {j} is infeasible at 0 and at 1")
            if boxes[0] is None or boxes[1] is None:
                lb, ub = boxes[1] if boxes[0] is None else boxes[0]
                fixed += 1
                moved = True
                continue
            nl = np.maximum(lb, np.minimum(boxes[0][0], boxes[1][0]))
            nu = np.minimum(ub, np.maximum(boxes[0][1], boxes[1][1]))
            moved |= bool((nl > lb + 1e-9 * (1 + np.abs(lb))).any()
                          or (nu < ub - 1e-9 * (1 + np.abs(ub))).any())
            lb, ub = nl, nu
        A, lo, hi, c = tighten_coefficients(A, lo, hi, lb, ub, bins, integer)
        coefs += c
        if c:
            prop = Propagator(A, lo, hi)
            lb, ub = prop(lb, ub, integer, rounds=prop_rounds)
        if not moved and not c:
            break
    cont = ~integer
    tightened = int(((lb[cont] > lb1[cont] + 1e-9) | (ub[cont] < ub1[cont] - 1e-9)).sum())
    out = replace(std, lb=lb, ub=np.maximum(ub, lb), A=A, lo=lo, hi=hi, _qp=None, _socs=None)
    return Probed(out, fixed, tightened, coefs, probes, time.perf_counter() - t0)
