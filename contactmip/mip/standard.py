"""The compiled model every back-end reads: column bounds and integrality, linear rows
``lo <= A x <= hi``, second-order cones, and the cost as weighted squares
``sum_k w_k (F_k x + g_k)^2 + q.x + c0``; with the independent residuals of a point.

A cone is ``||x|| <= t`` or the rotated ``||x||^2 <= u v`` on affine terms of the columns (the
footstep planner's reachability cones, thesis eqs. 2.5-2.6).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .bigm import BigMReport
from .kernels import csr_parts, squares_cost, violations


@dataclass
class Cone:
    """``kind == "soc"``: ||G[1:] x + h[1:]|| <= G[0] x + h[0].
    ``kind == "rsoc"``: ||G[2:] x + h[2:]||^2 <= (G[0] x + h[0]) (G[1] x + h[1]), both >= 0."""

    kind: str
    G: sp.csr_array
    h: np.ndarray
    name: str = ""

    def residual(self, x: np.ndarray) -> float:
        """Amount by which ``x`` violates the cone (0 when inside)."""
        v = self.G @ x[: self.G.shape[1]] + self.h
        if self.kind == "soc":
            return max(0.0, float(np.linalg.norm(v[1:]) - v[0]))
        u, w, rest = v[0], v[1], v[2:]
        viol = max(0.0, -u, -w)
        # ||rest||^2 <= u w  <=>  ||(2 rest, u - w)|| <= u + w
        return max(viol, float(np.hypot(2 * np.linalg.norm(rest), u - w) - (u + w)) / 2)


@dataclass
class StandardForm:
    """A compiled model: what back-ends read.

    Cost = sum_k w_k (F_k x + g_k)^2 + q.x + c0; rows lo <= A x <= hi; cones; bounds; integrality.
    """

    lb: np.ndarray
    ub: np.ndarray
    integer: np.ndarray  # bool per column (binaries are integers in [0, 1])
    A: sp.csr_array
    lo: np.ndarray
    hi: np.ndarray
    cones: list[Cone]
    F: sp.csr_array
    g: np.ndarray
    w: np.ndarray
    q: np.ndarray
    c0: float
    names: "VarNames"
    bigm: BigMReport | None = None
    problem_class: str = "generic"
    row_names: list[tuple[int, str]] = field(default_factory=list)  # (first row, block name)
    _qp: tuple | None = field(default=None, repr=False, compare=False)
    _socs: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def n(self) -> int:
        return self.lb.size

    @property
    def m(self) -> int:
        return self.A.shape[0]

    def objective(self, x: np.ndarray) -> float:
        return float(squares_cost(*csr_parts(self.F), self.g, self.w, self.q, float(self.c0),
                                  np.asarray(x, dtype=float)))

    def qp(self) -> tuple[sp.csc_array, np.ndarray, float]:
        """The cost as 0.5 x'P x + p.x + const (computed once; the cost data are not changed
        after compile)."""
        if self._qp is None:
            F = sp.csr_array(self.F)
            WF = sp.csr_array((F.data * np.repeat(self.w, np.diff(F.indptr)), F.indices,
                               F.indptr), shape=F.shape)          # diag(w) F, row by row
            P = sp.csc_array(2.0 * (F.T @ WF))
            p = 2.0 * (WF.T @ self.g) + self.q
            self._qp = (P, p, float(self.w @ (self.g * self.g) + self.c0))
        return self._qp

    def soc_stack(self) -> tuple[sp.csr_array, np.ndarray, list[int]]:
        """Every cone in second-order form, stacked: (G, h, cone sizes), G with n columns, each
        cone as ||G[1:] x + h[1:]|| <= G[0] x + h[0]; a rotated cone becomes
        ||(u - v, 2 r)|| <= u + v. Computed once, in one sparse product for all cones."""
        if self._socs is None:
            sizes = np.array([c.G.shape[0] for c in self.cones], dtype=int)
            G = sp.vstack([sp.csr_array((c.G.data, c.G.indices, c.G.indptr),
                                        shape=(c.G.shape[0], self.n)) for c in self.cones],
                          format="csr") if self.cones else sp.csr_array((0, self.n))
            h = np.concatenate([c.h for c in self.cones]) if self.cones else np.zeros(0)
            # T maps each rotated cone's rows (u, v, r) to (u + v, u - v, 2 r), others unchanged
            rotated = np.array([c.kind == "rsoc" for c in self.cones], dtype=bool)
            first = np.cumsum(sizes) - sizes
            pos = np.arange(h.size) - np.repeat(first, sizes)  # row within its cone
            is_rot = np.repeat(rotated, sizes)
            diag = np.where(is_rot & (pos >= 2), 2.0, np.where(is_rot & (pos == 1), -1.0, 1.0))
            u = first[rotated]
            rows = np.concatenate([np.arange(h.size), u, u + 1])
            cols = np.concatenate([np.arange(h.size), u + 1, u])
            vals = np.concatenate([diag, np.ones(2 * u.size)])
            T = sp.csr_array((vals, (rows, cols)), shape=(h.size, h.size))
            self._socs = (sp.csr_array(T @ G), T @ h, sizes.tolist())
        return self._socs

    def residuals(self, x: np.ndarray) -> dict:
        """Independent check of a point: worst violation of each constraint family."""
        x = np.asarray(x, dtype=float)
        rows, bounds, ints = violations(*csr_parts(self.A), self.lo, self.hi, self.lb, self.ub,
                                        self.integer, x)
        return {"rows": rows, "bounds": bounds, "integrality": ints,
                "cones": float(max((c.residual(x) for c in self.cones), default=0.0))}

    def satisfied(self, x: np.ndarray, tol: float = 1e-6) -> bool:
        """Whether the worst residual of ``x`` (:meth:`residuals`) is within tol (1 + max |x_j|)
        -- the feasibility test of incumbents and warm starts."""
        x = np.asarray(x, dtype=float)
        return max(self.residuals(x).values()) <= tol * (1.0 + float(np.abs(x).max(initial=0.0)))

    def row_block(self, i: int) -> str:
        starts = [s for s, _ in self.row_names]
        k = bisect.bisect_right(starts, i) - 1
        return self.row_names[k][1] if k >= 0 else f"row{i}"


class VarNames:
    """Element names ``block[i,j]`` computed on demand from the variable blocks."""

    def __init__(self, blocks: list[tuple[int, str, tuple[int, ...]]]):
        self.blocks = blocks
        self._starts = [b[0] for b in blocks]

    def __call__(self, j: int) -> str:
        k = bisect.bisect_right(self._starts, j) - 1
        start, name, shape = self.blocks[k]
        if shape == ():
            return name
        index = np.unravel_index(j - start, shape)
        return f"{name}[{','.join(str(int(i)) for i in index)}]"
