"""The linear maps of a piecewise polynomial's coefficients: boundary and continuity rows
(eq. 3.21), face polynomials b - a' P_j(t) (eq. 3.9) and the derivative cost (eqs. 3.18-3.19).

Coefficients are flattened (piece j, basis index k, coordinate) into one vector of length
N (d+1) n; every builder (mixed-integer or convex) reads the same maps.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from contactmip.mip.adapters import psd_squares

from .basis import Basis, derivative_gram, derivative_row
from .errors import UAVError
from .trajectory import BoundaryConditions, PiecewisePolynomial


class TrajectorySpace:
    """N pieces of a basis in n dimensions with the given piece durations (seconds)."""

    def __init__(self, basis: Basis, n_pieces: int, dim: int, durations):
        if n_pieces < 1:
            raise UAVError(f"need at least one piece, got {n_pieces}")
        self.basis, self.N, self.n = basis, int(n_pieces), int(dim)
        self.durations = np.broadcast_to(np.asarray(durations, dtype=float), (self.N,)).copy()
        self.durations.setflags(write=False)
        if (self.durations <= 0).any() or not np.isfinite(self.durations).all():
            raise UAVError("piece durations must be finite and positive")
        self.block = basis.size * self.n
        self.nvar = self.N * self.block
        self._equalities: dict[int, np.ndarray] = {}  # equality_rows by continuity
        self._squares: dict[tuple, tuple] = {}        # cost_squares by (order, weight)

    def value_rows(self, j: int, t: float, order: int) -> np.ndarray:
        """(n, nvar): rows giving the physical order-th derivative of piece j at its time t."""
        w = self.basis.T @ derivative_row(self.basis.degree, t, order)   # weight per basis fn
        R = np.zeros((self.n, self.nvar))
        R[:, j * self.block:(j + 1) * self.block] = np.kron(w, np.eye(self.n))
        return R / self.durations[j] ** order

    def equality_rows(self, bc: BoundaryConditions, continuity: int) -> tuple[np.ndarray, np.ndarray]:
        """Start/goal derivatives 0..min(continuity, 2) and continuity of 0..continuity. The
        rows depend only on ``continuity`` and are built once (the planner's warm start and
        polish ask for them a dozen times)."""
        if bc.dim != self.n:
            raise UAVError(f"boundary conditions are {bc.dim}-D, the trajectory {self.n}-D")
        ends = min(continuity, 2) + 1
        if continuity not in self._equalities:
            rows = []
            for s in range(ends):
                rows += [self.value_rows(0, 0.0, s), self.value_rows(self.N - 1, 1.0, s)]
            for s in range(continuity + 1):
                for j in range(self.N - 1):
                    rows.append(self.value_rows(j, 1.0, s) - self.value_rows(j + 1, 0.0, s))
            self._equalities[continuity] = np.vstack(rows)
        rhs = [v for s in range(ends) for v in (bc.start_derivatives()[s], bc.goal_derivatives()[s])]
        rhs.append(np.zeros((continuity + 1) * (self.N - 1) * self.n))
        return self._equalities[continuity], np.concatenate(rhs)

    def face_rows(self, pieces, A: np.ndarray, b: np.ndarray) -> tuple[sp.csr_array, np.ndarray]:
        """Power coefficients of q_{j,l}(t) = b_l - a_l' P_j(t) for j in ``pieces`` and every
        face l (eq. 3.9), ordered (piece, face, power): returns (M, c) with q = M x + c."""
        pieces = np.atleast_1d(np.asarray(pieces, dtype=int))
        d1, m = self.basis.size, A.shape[0]
        blk = sp.csr_array(self.face_block(A))
        k = pieces.size  # the block repeated down the rows, shifted to each piece's columns
        indices = (blk.indices[None, :] + (pieces * self.block)[:, None]).reshape(-1)
        indptr = np.concatenate([[0], (blk.indptr[1:][None, :] + blk.nnz * np.arange(k)[:, None]).reshape(-1)])
        M = sp.csr_array((np.tile(blk.data, k), indices, indptr), shape=(k * blk.shape[0], self.nvar))
        c = np.zeros((pieces.size, m, d1))
        c[:, :, 0] = b
        return M, c.reshape(-1)

    def face_block(self, A: np.ndarray) -> np.ndarray:
        """(m (d+1), block): power coefficients of -a_l' P(t) from one piece's coefficients,
        ordered (face, power) -- the dense block of ``face_rows``."""
        return -np.einsum("ln,ki->likn", A, self.basis.T).reshape(A.shape[0] * self.basis.size,
                                                                 self.block)

    def sample_rows(self, pieces, A: np.ndarray, times) -> sp.csr_array:
        """Rows R with R @ x = a_l' P_j(t) for j in ``pieces``, t in ``times`` and face l,
        ordered (piece, time, face): one dense block, shifted to each piece's columns."""
        return self.rows_matrix(*self.sample_entries(pieces, A, times))

    def sample_entries(self, pieces, A: np.ndarray, times) -> tuple[np.ndarray, np.ndarray]:
        """``sample_rows`` as (values, columns), each (rows, block): every row has one entry
        per coefficient of its piece."""
        pieces = np.atleast_1d(np.asarray(pieces, dtype=int))
        W = np.vander(np.asarray(times, dtype=float), self.basis.size, increasing=True) @ self.basis.T.T
        block = np.einsum("tk,li->tlki", W, A).reshape(len(W) * A.shape[0], self.block)
        h, k = block.shape[0], pieces.size
        cols = (np.arange(self.block)[None, :] + (pieces * self.block)[:, None])   # (k, block)
        return (np.broadcast_to(block, (k, h, self.block)).reshape(k * h, self.block),
                np.repeat(cols[:, None, :], h, axis=1).reshape(k * h, self.block))

    def rows_matrix(self, values: np.ndarray, columns: np.ndarray) -> sp.csr_array:
        """The CSR matrix of rows given as ``sample_entries`` does (one entry per coefficient
        of a piece per row)."""
        return sp.csr_array((values.ravel(), columns.ravel(),
                             np.arange(values.shape[0] + 1) * self.block),
                            shape=(values.shape[0], self.nvar))

    def cost_matrix(self, order: int, weight: float) -> np.ndarray:
        """Q with x' Q x = weight * sum_j int_0^1 ||P_j^(order)(t)||^2 dt (normalised time, as
        the original; eqs. 3.18, 3.19)."""
        G = self.piece_gram(order)
        return weight * np.kron(np.eye(self.N), np.kron(G, np.eye(self.n)))

    def piece_gram(self, order: int) -> np.ndarray:
        """G with c' G c = int_0^1 (d^order/dt^order sum_k c_k phi_k)^2 dt for one piece's
        coefficients c of one coordinate (the block both cost forms repeat)."""
        T = self.basis.T
        return T @ derivative_gram(self.basis.degree, order) @ T.T

    def cost_squares(self, order: int, weight: float) -> tuple[sp.coo_array, np.ndarray]:
        """(F, w) with x' Q x = sum_i w_i (F x)_i^2 for Q = ``cost_matrix(order, weight)``: one
        piece's Gram by its eigen-decomposition, repeated per piece and coordinate (built once
        per (order, weight); the mixed-integer models take the cost in this form)."""
        key = (int(order), float(weight))
        if key not in self._squares:
            R, lam = psd_squares(weight * self.piece_gram(order))
            one = np.kron(R, np.eye(self.n))          # rows (eigenvector, coordinate)
            F = sp.csr_array(sp.block_diag([one] * self.N))
            F.eliminate_zeros()       # block_diag keeps the dense blocks' zeros; SCIP takes rows
            self._squares[key] = (sp.coo_array(F), np.tile(np.repeat(lam, self.n), self.N))
        return self._squares[key]

    def trajectory(self, x: np.ndarray) -> PiecewisePolynomial:
        C = np.asarray(x[:self.nvar], dtype=float).reshape(self.N, self.basis.size, self.n)
        return PiecewisePolynomial(self.basis, C, self.durations)


def default_cost_order(degree: int) -> int:
    """Velocity for degree 1 (Fig. 3-4 f), jerk for degree 3 (eq. 3.19), snap for >= 4 (3.18)."""
    return min(degree, 4)


def default_continuity(degree: int) -> int:
    """Position, velocity and acceleration (eq. 3.21), as far as the degree allows."""
    return min(degree - 1, 2)
