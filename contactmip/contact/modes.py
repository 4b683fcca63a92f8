"""The binary combinations of a step's complementarity pairs that no point needs (thesis 5.3.1).

Each pair ``0 <= w_i _|_ y_i >= 0`` has a binary ``z_i`` (eq. 5.5: ``z_i = 1`` gap zero, force
free; ``z_i = 0`` force zero, gap free). A pair whose force is zero satisfies the ``z = 0`` rows
(its gap is within its big-M bound), and a pair whose gap is zero satisfies the ``z = 1`` rows,
so any point ``(x+, u, w)`` of the step's rows may take, with the same ``x+`` and ``u``, the
binaries chosen here per frictional contact ``(cn, beta+, beta-, lambda)``, after *reducing* its
friction weights, ``beta+, beta- -= min(beta+, beta-)`` (the dynamics see only ``beta+ - beta-``,
eq. 5.1; the cone gap ``mu cn - beta+ - beta-`` only grows; where both were positive both beta
gaps ``lambda +- t'Jv`` are zero, so ``lambda = 0``):

- ``cn = 0`` (separate): then ``beta = 0`` (the cone gap ``mu cn - beta+ - beta- >= 0``) and the
  cone gap is 0, so ``z = (0, 0, 0, 1)``: lambda stays free, as it is;
- ``cn > 0``: ``z_cn = 1``; ``z_b+ = 1`` if ``beta+ > 0``, else ``z_b- = 1`` if ``beta- > 0``,
  else (cone gap ``mu cn > 0``, so ``lambda = 0`` and ``t'Jv = 0``: sticking) ``z_b+ = 1``, whose
  gap ``lambda + t'Jv`` is zero; ``z_lam = [lambda > 0]``.

These satisfy ``z_b+ + z_b- = z_cn`` and ``z_cn + z_lam >= 1`` (Stewart-Trinkle's separate,
stick +-, slide +-: 5 of a contact's 16 combinations), and per limited joint
``z_jlo + z_jhi <= 1`` (``q+`` cannot sit on both limits when ``q_lo < q_hi``, so one of the
two forces is zero). The rows ``lo <= C z <= hi`` therefore cut off no ``(x+, u)`` of the step,
only binary combinations whose points are points of kept ones.
"""
from __future__ import annotations

import numpy as np

from .errors import InvalidStateError
from .lcs import LCS


def friction_groups(lcs: LCS) -> list[tuple[int, int, int, int]]:
    """``(cn, beta+, beta-, lam)`` pair indices of each frictional contact, read from the
    LCS's cone rows (``Yw[lam, cn] = mu``, ``Yw[beta, lam] = 1``)."""
    s = lcs.slices
    out = []
    for j, lam in enumerate(range(s["lam"].start, s["lam"].stop)):
        cn = s["cn"].start + int(np.flatnonzero(lcs.Yw[lam, s["cn"]])[0])
        bp, bm = s["beta"].start + 2 * j, s["beta"].start + 2 * j + 1
        if lcs.Yw[bp, lam] != 1.0 or lcs.Yw[bm, lam] != 1.0:
            raise InvalidStateError("LCS friction layout: beta rows do not follow lam (lcs.KINDS)")
        out.append((cn, bp, bm, lam))
    return out


def mode_cuts(lcs: LCS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(C, lo, hi)`` with ``lo <= C z <= hi`` over the step's ``nf`` binaries (module doc)."""
    rows, lo, hi = [], [], []

    def row(a, b, *terms):
        r = np.zeros(lcs.nf)
        for i, v in terms:
            r[i] += v
        rows.append(r)
        lo.append(a)
        hi.append(b)
    for cn, bp, bm, lam in friction_groups(lcs):
        row(0.0, 0.0, (bp, 1), (bm, 1), (cn, -1))
        row(1.0, np.inf, (cn, 1), (lam, 1))
    s = lcs.slices
    for jl, jh in zip(range(s["jlo"].start, s["jlo"].stop), range(s["jhi"].start, s["jhi"].stop)):
        row(-np.inf, 1.0, (jl, 1), (jh, 1))
    return np.array(rows).reshape(-1, lcs.nf), np.array(lo), np.array(hi)


def canonical(lcs: LCS, w: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A step's forces with the friction weights reduced, and the binaries the module doc
    chooses, for a point such as an LCP solution (a force counts as positive where it exceeds
    its gap). The caller checks the point against its rows."""
    w0 = np.asarray(w, dtype=float)
    w = w0.copy()
    groups = friction_groups(lcs)
    for _, bp, bm, _ in groups:
        m = min(w[bp], w[bm])
        if m > 0:
            w[bp] -= m
            w[bm] -= m
    y = np.asarray(y, dtype=float) + lcs.Yw @ (w - w0)  # the cone gaps grew
    z = (w > np.maximum(y, 0.0)).astype(np.int8)
    for cn, bp, bm, lam in groups:
        if not z[cn]:
            z[bp] = z[bm] = 0
            z[lam] = 1
        elif z[bp] == z[bm]:
            z[bp], z[bm] = (1, 0) if w[bp] >= w[bm] else (0, 1)
    s = lcs.slices
    jl, jh = np.arange(s["jlo"].start, s["jlo"].stop), np.arange(s["jhi"].start, s["jhi"].stop)
    both = (z[jl] == 1) & (z[jh] == 1)
    z[np.where(w[jl] >= w[jh], jh, jl)[both]] = 0
    return w, z
