"""A polynomial nonnegative on [0, 1], as sums of squares (thesis 3.2.3, eqs. 3.9-3.17).

q(t) >= 0 on [0, 1] iff q = t s1 + (1 - t) s2 (d odd) or q = s1 + t (1 - t) s2 (d even), with
s1, s2 sums of squares (eqs. 3.10-3.11), i.e. s(t) = z' Q z with z = (1, t, ..., t^k) and
Q PSD. Gram entries are kept as the upper triangle stacked column by column (Clarabel's
PSDTriangleConeT order). For the mixed-integer layer: degree 1 reduces to q(0), q(1) >= 0
(eq. 3.12, the constant multipliers eliminated), degree 2-3 to rotated second-order cones on 2x2
Gram matrices (eqs. 3.15-3.17); degree >= 4 needs PSD cones and is solved with a fixed
assignment by ``smooth``.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from ..mip import Model, Var
from ..mip.expr import Affine
from .errors import UAVError


@dataclass(frozen=True)
class SOSStructure:
    """Gram sizes of the two multipliers and L: power coefficients of q = L @ gram_entries."""

    degree: int
    sizes: tuple[int, int]
    L: np.ndarray            # (d+1, n_entries)
    diagonal: np.ndarray     # bool per entry: a Gram diagonal entry (>= 0)

    @property
    def n_entries(self) -> int:
        return self.L.shape[1]


def triangle_pairs(size: int) -> list[tuple[int, int]]:
    """(i, j), i <= j, of a size x size Gram matrix, upper triangle column by column."""
    return [(i, j) for j in range(size) for i in range(j + 1)]


@lru_cache(maxsize=None)
def sos_structure(degree: int, offdiag: float = 2.0) -> SOSStructure:
    """Decomposition (3.10) for degree d; ``offdiag`` is the weight of an off-diagonal entry in
    s(t) (2 for plain Gram entries, sqrt(2) for svec-scaled ones)."""
    d = int(degree)
    if d < 1:
        raise UAVError(f"SOS conditions need degree >= 1, got {degree}")
    if d % 2:
        prefactors = ([0.0, 1.0], [1.0, -1.0])          # t, 1 - t
        sizes = ((d + 1) // 2, (d + 1) // 2)
    else:
        prefactors = ([1.0], [0.0, 1.0, -1.0])          # 1, t (1 - t)
        sizes = (d // 2 + 1, d // 2)
    cols, diag = [], []
    for w, s in zip(prefactors, sizes):
        for i, j in triangle_pairs(s):
            e = np.zeros(2 * s - 1)
            e[i + j] = 1.0 if i == j else offdiag
            c = np.zeros(d + 1)
            full = np.convolve(w, e)
            c[:full.size] = full[:d + 1]
            cols.append(c)
            diag.append(i == j)
    return SOSStructure(d, sizes, np.array(cols).T, np.array(diag))


def add_nonnegative(m: Model, Q: Affine, degree: int, z: Var | None = None,
                    multiplier_bound: float = 100.0, name: str = "sos") -> Var | None:
    """Require K polynomials q_k(t) >= 0 on [0, 1] (optionally only where binary z_k = 1).

    ``Q`` holds their power coefficients, polynomial-major (size K (d+1)). Returns the Gram
    entries (K, n_entries) (None for degree 1). Multipliers are bounded by ``multiplier_bound``
    (the original's 100) so that big-M exists.
    """
    d = int(degree)
    K, rem = divmod(Q.size, d + 1)
    if rem:
        raise UAVError(f"{name}: {Q.size} coefficients is not a multiple of degree + 1 = {d + 1}")
    if z is not None and z.size != K:
        raise UAVError(f"{name}: {z.size} binaries for {K} polynomials")
    if d == 1:   # eq. 3.12: q = t s1 + (1 - t) s2 with constants s >= 0  <=>  q(0), q(1) >= 0
        ends = sp.kron(sp.identity(K), np.array([[1.0, 0.0], [1.0, 1.0]]), format="csr")
        con = ends @ Q >= 0.0
        if z is None:
            m.add(con, name)
        else:
            m.implies(Var(np.repeat(z.idx.reshape(-1), 2)), con, name=name)
        return None
    st = sos_structure(d)
    if max(st.sizes) > 2:
        raise UAVError(f"degree {d} needs {max(st.sizes)}x{max(st.sizes)} PSD Gram matrices, "
                       f"which the mixed-integer layer does not take; plan with degree <= 3 and "
                       f"re-solve with the assignment fixed (uav.smooth)")
    lb = np.where(st.diagonal, 0.0, -multiplier_bound)
    S = m.add_vars((K, st.n_entries), lb=np.broadcast_to(lb, (K, st.n_entries)),
                   ub=multiplier_bound, name=f"{name}.gram")
    identity = Q - sp.kron(sp.identity(K), st.L, format="csr") @ S.flatten()
    if z is None:
        m.add(identity == 0.0, name)
    else:
        m.implies(Var(np.repeat(z.idx.reshape(-1), d + 1)), identity == 0.0, name=name)
    # each 2x2 Gram [[a, b], [b, c]] >= 0  <=>  b^2 <= a c, a, c >= 0 (eqs. 3.15-3.17)
    offset = 0
    for s in st.sizes:
        if s == 2:
            for k in range(K):
                m.add_rsoc(S[k, offset], S[k, offset + 2], S[k, offset + 1], name=f"{name}.gram")
        offset += s * (s + 1) // 2
    return S
