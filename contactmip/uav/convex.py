"""With the piece-to-polytope assignment fixed the problem is convex: one SDP with SOS Gram
matrices as PSD cones (thesis 3.2.5), solved with Clarabel.

Used for the degree-5 min-snap re-solve (``smooth``), to polish a mixed-integer incumbent, and as
the independent reference in tests (each assignment of a tiny world solved on its own).
"""
from __future__ import annotations

from dataclasses import dataclass
import time

import clarabel
import numpy as np
import scipy.sparse as sp

from contactmip.mip.adapters import solve_conic

from .sos import sos_structure
from .space import TrajectorySpace
from .trajectory import BoundaryConditions, PiecewisePolynomial

SQRT2 = float(np.sqrt(2.0))


@dataclass
class ConvexSolution:
    """One assignment's SOS program: status optimal | infeasible | error."""

    status: str
    trajectory: PiecewisePolynomial | None
    objective: float
    time: float
    message: str = ""


def solve_fixed(space: TrajectorySpace, bc: BoundaryConditions, constraints, continuity: int,
                cost_order: int, cost_weight: float = 0.01, coefficient_bound: float = 100.0,
                multiplier_bound: float = 100.0) -> ConvexSolution:
    """min cost s.t. eq. 3.21 and, for every (j, A, b) in ``constraints``, A P_j(t) <= b for all
    t in [0, 1] (eqs. 3.5, 3.10-3.11 with PSD Gram matrices). Bounds as in the mixed-integer
    model: |coefficients| <= coefficient_bound, Gram entries within multiplier_bound."""
    t0 = time.perf_counter()
    d = space.basis.degree
    st = sos_structure(d, SQRT2)          # Gram entries in Clarabel's svec scaling
    groups = [(int(j), np.asarray(A, float), np.asarray(b, float)) for j, A, b in constraints]
    K = sum(A.shape[0] for _, A, _ in groups)
    n_s = K * st.n_entries
    n = space.nvar + n_s

    E, e_rhs = space.equality_rows(bc, continuity)
    # q = M x + c = L s for every face polynomial, s its Gram entries (face-major, as the
    # cones); assembled densely per piece, then every row as one set of index triplets
    # (small; scipy's per-call overhead was most of a solve)
    d1, nvar = space.basis.size, space.nvar
    M = np.zeros((K * d1, nvar))
    c = np.zeros(K * d1)
    row = 0
    for j, A, b in groups:
        m = A.shape[0]
        M[row:row + m * d1, j * space.block:(j + 1) * space.block] = space.face_block(A)
        c[row:row + m * d1:d1] = b
        row += m * d1
    Lr, Lc = np.nonzero(st.L)
    L_rows = (np.arange(K)[:, None] * d1 + Lr).ravel()
    L_cols = (np.arange(K)[:, None] * st.n_entries + Lc).ravel()

    # bounds and cones, each row +-1 on one column: x <= ub, -C <= bound, -s_offdiag <= bound,
    # then every Gram matrix in its cone (the multiplier columns in order, one block)
    diag = np.tile(st.diagonal, K)
    s_ub = np.where(diag, multiplier_bound, SQRT2 * multiplier_bound)
    s_cols = nvar + np.arange(n_s)
    bound_cols = np.concatenate([np.arange(n), np.arange(nvar), s_cols[~diag], s_cols])
    bound_vals = np.concatenate([np.ones(n), -np.ones(nvar + (~diag).sum() + n_s)])
    nn_count = n + nvar + int((~diag).sum())

    # all rows as one set of triplets: [E 0; M -L] (zero cone), then the bound rows
    e_r, e_c = np.nonzero(E)
    m_r, m_c = np.nonzero(M)
    n_zero = E.shape[0] + K * d1
    rows = np.concatenate([e_r, E.shape[0] + m_r, E.shape[0] + L_rows,
                           n_zero + np.arange(bound_cols.size)])
    cols = np.concatenate([e_c, m_c, nvar + L_cols, bound_cols])
    vals = np.concatenate([E[e_r, e_c], M[m_r, m_c], -np.tile(st.L[Lr, Lc], K), bound_vals])
    A = sp.csc_matrix((vals, (rows, cols)), shape=(n_zero + bound_cols.size, n))
    b = np.concatenate([e_rhs, -c, np.full(nvar, coefficient_bound), s_ub,
                        np.full(nvar, coefficient_bound), s_ub[~diag], np.zeros(n_s)])
    cones = [clarabel.ZeroConeT(n_zero), clarabel.NonnegativeConeT(nn_count)]
    cones += [clarabel.NonnegativeConeT(1) if size == 1 else clarabel.PSDTriangleConeT(size)
              for _ in range(K) for size in st.sizes]
    Q = space.cost_matrix(cost_order, cost_weight)
    P = sp.csc_matrix(np.triu(2.0 * Q))
    P.resize((n, n))
    ans = solve_conic(P, np.zeros(n), A, b, cones, tol=1e-10)
    elapsed = time.perf_counter() - t0
    if ans.status == "optimal":
        traj = space.trajectory(ans.x)
        x = ans.x[:space.nvar]
        return ConvexSolution("optimal", traj, float(x @ Q @ x), elapsed, ans.message)
    if ans.status == "infeasible":
        return ConvexSolution("infeasible", None, np.inf, elapsed, ans.message)
    return ConvexSolution("error", None, np.nan, elapsed, ans.message)


def solve_fixed_with(options, space: TrajectorySpace, bc: BoundaryConditions,
                     constraints) -> ConvexSolution:
    """``solve_fixed`` with a PlannerOptions' continuity, cost order and weight, and bounds."""
    return solve_fixed(space, bc, constraints, options.smoothness, options.order,
                       options.cost_weight, options.coefficient_bound, options.multiplier_bound)
