"""A sparse dual active-set QP engine for the node relaxations (Goldfarb & Idnani 1983, in
the least-distance form DAQP uses: Arnstrom et al. 2022), written for our structure.

    min 0.5 x'Hx + f'x   s.t.  bl <= [I; A] x <= bu        (rows with bl == bu: equalities)

With H = R'R and w = R x + R^-T f this is min 0.5 ||w||^2 s.t. dl <= M w <= du, M = [I; A] R^-1.
The cost of the contact MIQPs is block diagonal, so M keeps the sparsity of A: the primal check
of an iteration touches nnz(M) entries instead of DAQP's dense (n + m) x n. The working set's
Gram matrix M_W M_W' is held as a dense LDL' factor, updated when a constraint joins and
downdated when one leaves; a solve starts from the previous solve's working set (the warm start
between parent and child). Multipliers come out in DAQP's convention (H x + f + [I; A]' lam = 0,
positive on upper sides), so the node solver certifies its bound from them as from DAQP's.
"""
from __future__ import annotations

import numba
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import BackendUnavailable
from .engine import ACTIVE, IMMUTABLE, LOWER, QPAnswer

# reassociation lets the triangular solves' dot products vectorise (~1.4x); no "nnan"/"ninf":
# the sides hold infinities and the kernels test for them
_jit = numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz", "arcp"})


@_jit
def _row_dot(Mp, Mi, Mx, i, w):
    s = 0.0
    for q in range(Mp[i], Mp[i + 1]):
        s += Mx[q] * w[Mi[q]]
    return s


@_jit
def _add(Mp, Mi, Mx, k, sk, W, side, nW, L, D, scratch, tol):
    """Append constraint k (side sk) to the LDL' factor of G_WW; returns the new pivot, or
    -1.0 (factor unchanged) when m_k is dependent on the working set (pivot <= tol)."""
    for q in range(Mp[k], Mp[k + 1]):
        scratch[Mi[q]] = Mx[q]
    y = L[nW]
    for a in range(nW):
        i = W[a]
        s = 0.0
        for q in range(Mp[i], Mp[i + 1]):
            s += Mx[q] * scratch[Mi[q]]
        y[a] = side[a] * sk * s
    for q in range(Mp[k], Mp[k + 1]):
        scratch[Mi[q]] = 0.0
    # forward solve L z = g (unit lower), then l = z / D
    piv = 1.0  # rows of M are normalised: m_k . m_k = 1
    for a in range(nW):
        z = y[a]
        for b in range(a):
            z -= L[a, b] * y[b]
        y[a] = z
    for a in range(nW):
        piv -= y[a] * y[a] / D[a]
        y[a] = y[a] / D[a]
    if piv <= tol or nW == W.size - 1:  # at most n independent rows in n dimensions
        return -1.0
    L[nW, nW] = 1.0
    D[nW] = piv
    W[nW] = k
    side[nW] = sk
    return piv


@_jit
def _remove(p, W, side, eqW, mu, nW, L, D, work):
    """Delete position p of the working set: rank-one update of the trailing factor with
    column p (Gill, Golub, Murray & Saunders), then shift rows and columns."""
    for r in range(p + 1, nW):
        work[r] = L[r, p]
    alpha = D[p]
    for j in range(p + 1, nW):
        pj = work[j]
        dj = D[j] + alpha * pj * pj
        beta = pj * alpha / dj
        alpha = D[j] * alpha / dj
        D[j] = dj
        for r in range(j + 1, nW):
            work[r] -= pj * L[r, j]
            L[r, j] += beta * work[r]
    for r in range(p, nW - 1):
        for c in range(p):
            L[r, c] = L[r + 1, c]
        for c in range(p, r + 1):
            L[r, c] = L[r + 1, c + 1]
        L[r, r] = 1.0
        D[r] = D[r + 1]
        W[r] = W[r + 1]
        side[r] = side[r + 1]
        eqW[r] = eqW[r + 1]
        mu[r] = mu[r + 1]
    for c in range(nW):
        L[nW - 1, c] = 0.0
    return nW - 1


@_jit
def _csp(b, nW, L, D, z, valid, out):
    """Solve L D L' out = -b (the working set's equality-constrained dual). ``z`` holds the
    forward solution L z = -b, of which the first ``valid`` entries are still current (rows
    above a change of the working set keep theirs, as DAQP does)."""
    for a in range(valid, nW):
        t = -b[a]
        for c in range(a):
            t -= L[a, c] * z[c]
        z[a] = t
    for a in range(nW):
        out[a] = z[a] / D[a]
    for a in range(nW - 1, 0, -1):  # L' out = z, row-wise (L is row-major)
        z = out[a]
        for c in range(a):
            out[c] -= L[a, c] * z


@_jit
def _keep(dl, du, W, side, eqW, mu, nW, L, D, inW, work):
    """The working set carried into a solve with new sides: sides that became infinite leave,
    equalities are re-marked."""
    a = 0
    while a < nW:
        i = W[a]
        if not np.isfinite(du[i] if side[a] > 0 else dl[i]):
            inW[i] = False
            nW = _remove(a, W, side, eqW, mu, nW, L, D, work)
            continue
        eqW[a] = dl[i] == du[i]
        a += 1
    return nW


@_jit
def ldp_solve(Mp, Mi, Mx, dl, du, W, side, eqW, mu, nW, L, D, inW, w, max_iter, primal_tol,
              dual_tol, sing_tol, scratch, work, b, mustar, zf, ray, skip, mu_diverged, stop):
    """Iterate from the working set W[:nW]; returns (flag, nW, iterations). flag 1: optimal
    (w, mu hold the solution), -1: infeasible (ray: a dual ray over all constraints, or the
    candidate ``s mu / |mu|`` once some |mu| exceeds ``mu_diverged``), -4: iteration limit,
    2: the dual objective reached ``stop`` (w, mu: the dual feasible iterate; inf: never).
    Equalities (dl == du) are never removed.

    After a full step mu solves the working set's equality-constrained dual, so the dual
    objective there is 0.5 ||w||^2 (Goldfarb & Idnani: it rises with every step)."""
    N = dl.size
    it = 0
    valid = 0
    last = -1  # the constraint added last
    for i in range(N):
        skip[i] = False
    for a in range(nW):  # the previous solve's multipliers are the dual feasible start
        if mu[a] < 0.0 and not eqW[a]:
            mu[a] = 0.0
    while it < max_iter:
        it += 1
        big = 0.0
        for a in range(nW):
            i = W[a]
            b[a] = side[a] * (du[i] if side[a] > 0 else dl[i])
            big = max(big, abs(mu[a]))
        if big > mu_diverged:
            # the dual iterates run off to infinity: an infeasible QP whose ray the dependent-
            # constraint test misses by rounding (a node cycled 10^4 iterations so). Then
            # M_W' s mu = -w is small beside |mu|, and s mu / |mu| is the candidate ray
            for i in range(N):
                ray[i] = 0.0
            for a in range(nW):
                ray[W[a]] = side[a] * mu[a] / big
            return -1, nW, it
        _csp(b, nW, L, D, zf, valid, mustar)
        valid = nW
        # dual feasibility of the step's target
        block, best = -1, np.inf
        for a in range(nW):
            if not eqW[a] and mustar[a] < -dual_tol:
                ratio = mu[a] / (mu[a] - mustar[a])
                if ratio < best or (ratio == best and mustar[a] < mustar[block]):
                    block, best = a, ratio
        if block >= 0:
            for a in range(nW):
                mu[a] += best * (mustar[a] - mu[a])
                if not eqW[a] and mu[a] < 0.0:
                    mu[a] = 0.0
            if W[block] == last and best == 0.0:
                # the constraint just added leaves at once: its violation was rounding, and
                # re-adding it would cycle (add, remove, add ...); it is left out of this solve
                skip[last] = True
            inW[W[block]] = False
            nW = _remove(block, W, side, eqW, mu, nW, L, D, work)
            valid = min(valid, block)
            continue
        for a in range(nW):
            mu[a] = mustar[a]
        # w = -M_W' s mu, then the most violated constraint outside W
        for j in range(w.size):
            w[j] = 0.0
        for a in range(nW):
            i = W[a]
            c = -side[a] * mu[a]
            for q in range(Mp[i], Mp[i + 1]):
                w[Mi[q]] += c * Mx[q]
        if stop < np.inf:
            ss = 0.0
            for j in range(w.size):
                ss += w[j] * w[j]
            if 0.5 * ss >= stop:
                return 2, nW, it
        k, sk, worst = -1, 1, primal_tol
        for i in range(N):
            if inW[i] or skip[i]:
                continue
            v = _row_dot(Mp, Mi, Mx, i, w)
            if v - du[i] > worst:
                k, sk, worst = i, 1, v - du[i]
            elif dl[i] - v > worst:
                k, sk, worst = i, -1, dl[i] - v
        if k < 0:
            return 1, nW, it
        carry = 0.0  # mu_k gained along dependent steps, kept when k joins
        while True:
            piv = _add(Mp, Mi, Mx, k, sk, W, side, nW, L, D, scratch, sing_tol)
            if piv > 0:
                last = k
                eqW[nW] = dl[k] == du[k]
                mu[nW] = carry
                inW[k] = True
                nW += 1
                break
            # dependent: s_k m_k = sum_a c_a s_a m_a with c = G^-1 g; moving t along
            # (mu_W - t c, mu_k = t) keeps w and raises the dual objective
            for a in range(nW):
                mustar[a] = L[nW, a]  # l = D^-1 L^-1 g; back-substitute for c
            for a in range(nW - 1, 0, -1):
                z = mustar[a]
                for c in range(a):
                    mustar[c] -= L[a, c] * z
            for a in range(nW):
                L[nW, a] = 0.0
            block, best = -1, np.inf
            for a in range(nW):
                if not eqW[a] and mustar[a] > dual_tol:
                    ratio = mu[a] / mustar[a]
                    if ratio < best:
                        block, best = a, ratio
            if block < 0:  # no side can give way: W + k is infeasible, unless k's violation
                # (the dual slope sum_a c_a b_a - b_k) is rounding: then k is left out
                bk = sk * (du[k] if sk > 0 else dl[k])
                slope, scale = -bk, abs(bk)
                for a in range(nW):
                    i = W[a]
                    t = mustar[a] * side[a] * (du[i] if side[a] > 0 else dl[i])
                    slope += t
                    scale += abs(t)
                if slope <= primal_tol * (1.0 + scale):
                    skip[k] = True
                    break
                for i in range(N):
                    ray[i] = 0.0
                for a in range(nW):
                    ray[W[a]] = -side[a] * mustar[a]
                ray[k] = sk
                return -1, nW, it
            for a in range(nW):
                mu[a] -= best * mustar[a]
                if not eqW[a] and mu[a] < 0.0:
                    mu[a] = 0.0
            carry += best
            inW[W[block]] = False
            nW = _remove(block, W, side, eqW, mu, nW, L, D, work)
            valid = min(valid, block)
            it += 1
    # out of iterations: where the multipliers have grown far (a cycle of an infeasible QP
    # below mu_diverged), their direction is offered as the candidate ray all the same
    big = 0.0
    for a in range(nW):
        big = max(big, abs(mu[a]))
    if big > 1e6:
        for i in range(N):
            ray[i] = 0.0
        for a in range(nW):
            ray[W[a]] = side[a] * mu[a] / big
        return -1, nW, it
    return -4, nW, it


@_jit
def _sides(Rtp, Rti, Rtx, f, Mp, Mi, Mx, bl, bu, norm, v, dl, du):
    """v = R^-T f and the least-distance sides d = b / |m| + M v; False when some bl > bu."""
    for j in range(v.size):
        s = 0.0
        for q in range(Rtp[j], Rtp[j + 1]):
            s += Rtx[q] * f[Rti[q]]
        v[j] = s
    for i in range(dl.size):
        if bl[i] > bu[i]:
            return False
        mv = _row_dot(Mp, Mi, Mx, i, v)
        dl[i] = bl[i] / norm[i] + mv
        du[i] = bu[i] / norm[i] + mv
    return True


@_jit
def _primal_dual(Rp, Ri, Rx, w, v, W, side, mu, nW, norm, x, lam):
    """x = R^-1 (w - v), and the multipliers of the working set in DAQP's convention."""
    for j in range(x.size):
        s = 0.0
        for q in range(Rp[j], Rp[j + 1]):
            s += Rx[q] * (w[Ri[q]] - v[Ri[q]])
        x[j] = s
    for i in range(lam.size):
        lam[i] = 0.0
    for a in range(nW):
        lam[W[a]] = side[a] * mu[a] / norm[W[a]]


@_jit
def _load(Mp, Mi, Mx, sense, dl, du, W, side, eqW, inW, L, D, scratch, tol):
    """A working set from constraint states (DAQP's bits): the immutable ones (equalities)
    first, then the other active ones, each added unless its side is infinite or it depends
    on those before it; returns its size."""
    nW = 0
    for phase in range(2):
        for k in range(sense.size):
            fixed = (sense[k] & IMMUTABLE) != 0
            if (phase == 0 and not fixed) or (phase == 1 and (fixed or (sense[k] & ACTIVE) == 0)):
                continue
            sk = -1 if sense[k] & LOWER else 1
            if not np.isfinite(du[k] if sk > 0 else dl[k]):
                continue
            if _add(Mp, Mi, Mx, k, sk, W, side, nW, L, D, scratch, tol) > 0:
                eqW[nW] = dl[k] == du[k]
                inW[k] = True
                nW += 1
            else:
                L[nW, :] = 0.0
    return nW


def _dense_csr(D: np.ndarray):
    """(indptr, indices, data) of a dense matrix's nonzeros, row by row (no scipy object)."""
    r, c = np.nonzero(D)
    indptr = np.zeros(D.shape[0] + 1, dtype=np.int64)
    np.cumsum(np.bincount(r, minlength=D.shape[0]), out=indptr[1:])
    return indptr, c.astype(np.int64), D[r, c]


@_jit
def _unit_rows(Ap, Ai, Ax, Rp, Ri, Rx, n):
    """M = [I; A] R^-1 with each row scaled to unit norm, as CSR (sorted columns, no zeros),
    and the norms (1 for a zero row): row i < n is row i of R^-1, row n + i is the sum over
    A[i, j] of row j of R^-1 (Gustavson's row-by-row product)."""
    m = Ap.size - 1
    cap = Rp[n]
    for i in range(m):
        k = 0
        for q in range(Ap[i], Ap[i + 1]):
            k += Rp[Ai[q] + 1] - Rp[Ai[q]]
        cap += min(k, n)
    Mp = np.zeros(n + m + 1, dtype=np.int64)
    Mi = np.empty(cap, dtype=np.int64)
    Mx = np.empty(cap)
    norm = np.ones(n + m)
    acc = np.zeros(n)
    seen = np.zeros(n, dtype=np.bool_)
    cols = np.empty(n, dtype=np.int64)
    nnz = 0
    for r in range(n + m):
        k = 0
        first, last = (0, 1) if r < n else (Ap[r - n], Ap[r - n + 1])
        for q in range(first, last):
            j, a = (r, 1.0) if r < n else (Ai[q], Ax[q])     # row r of I, or A's row entries
            for t in range(Rp[j], Rp[j + 1]):
                c = Ri[t]
                if not seen[c]:
                    seen[c] = True
                    cols[k] = c
                    k += 1
                acc[c] += a * Rx[t]
        row = np.sort(cols[:k])
        ss = 0.0
        for c in row:
            ss += acc[c] * acc[c]
        scale = 1.0 / np.sqrt(ss) if ss > 0.0 else 1.0
        if ss > 0.0:
            norm[r] = np.sqrt(ss)
        for c in row:
            if acc[c] != 0.0:
                Mi[nnz] = c
                Mx[nnz] = acc[c] * scale
                nnz += 1
            acc[c] = 0.0
            seen[c] = False
        Mp[r + 1] = nnz
    return Mp, Mi[:nnz].copy(), Mx[:nnz].copy(), norm


class SparseDualEngine:
    """The node solver's engine interface (as DaqpEngine): ``solve(f, bl, bu, sense)``,
    ``set_rows``, ``limit_iterations``. ``sense=None`` continues from the working set of the
    previous solve; a sense array (DAQP's bits) rebuilds the working set from it."""

    def __init__(self, H, f, A, bl, bu, sense, settings: dict | None = None):
        # mu_diverged: |mu| at which the dual iterates count as diverged (ldp_solve; its ray is
        # re-checked by the node solver): docs/tuning.md, "One-step controller: tick costs"
        s = {"primal_tol": 1e-6, "dual_tol": 1e-12, "sing_tol": 1e-12, "iter_limit": 10_000,
             "mu_diverged": 1e12, **(settings or {})}
        self.mu_diverged = float(s["mu_diverged"])
        self.primal_tol, self.dual_tol, self.sing_tol = s["primal_tol"], s["dual_tol"], s["sing_tol"]
        self.default_iterations = self.iterations = int(s["iter_limit"])
        self.n = H.shape[0]
        try:
            R = sla.cholesky(H, lower=False)
        except np.linalg.LinAlgError as err:
            raise BackendUnavailable("bnb: the node QP's Hessian is not positive definite") from err
        # LAPACK's triangular inverse: solve_triangular against I (the threaded dtrsm) took
        # 2-7x as long here, 24 to 400 columns
        Rinv = np.triu(sla.lapack.dtrtri(R, lower=0)[0])                # block diagonal like H
        self._R, self._Rt = _dense_csr(Rinv), _dense_csr(Rinv.T)
        self._set_M(A)
        N = self.N
        self.W = np.zeros(self.n + 1, dtype=np.int64)
        self.side = np.zeros(self.n + 1, dtype=np.int64)
        self.eqW = np.zeros(self.n + 1, dtype=np.bool_)
        self.mu = np.zeros(self.n + 1)
        self.L = np.zeros((self.n + 1, self.n + 1))
        self.D = np.ones(self.n + 1)
        self.inW = np.zeros(N, dtype=np.bool_)
        self.nW = 0
        self.w = np.zeros(self.n)
        self.scratch = np.zeros(self.n)
        self.work = np.zeros(self.n + 1)
        self.b = np.zeros(self.n + 1)
        self.mustar = np.zeros(self.n + 1)
        self.zf = np.zeros(self.n + 1)
        self.ray = np.zeros(N)
        self.skip = np.zeros(N, dtype=np.bool_)
        self.v, self.dl, self.du = np.zeros(self.n), np.zeros(N), np.zeros(N)
        self._pending = sense
        self.generation = 0

    def _set_M(self, A) -> None:
        if sp.issparse(A):
            A = A if A.format == "csr" else sp.csr_array(A)
            parts = (A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data.astype(float))
        else:
            parts = _dense_csr(np.asarray(A, dtype=float))
        self.Mp, self.Mi, self.Mx, self.norm = _unit_rows(*parts, *self._R, self.n)
        self.N = self.Mp.size - 1

    def set_rows(self, A) -> None:
        self._set_M(A)
        self._pending = self._sense_now()
        self.generation += 1  # snapshots of the old rows' factor no longer apply

    def snapshot(self) -> tuple:
        """The working set with its LDL' factor and multipliers, for :meth:`restore`."""
        k = self.nW
        return (self.generation, k, self.W[:k].copy(), self.side[:k].copy(), self.eqW[:k].copy(),
                self.mu[:k].copy(), self.L[:k, :k].copy(), self.D[:k].copy())

    def restore(self, snap: tuple) -> bool:
        """Continue the next solve from a :meth:`snapshot` of the same rows (a node's parent's
        final working set, without refactorising it); False when the rows changed since."""
        gen, k, W, side, eqW, mu, L, D = snap
        if gen != self.generation:
            return False
        self.W[:k], self.side[:k], self.eqW[:k], self.mu[:k], self.D[:k] = W, side, eqW, mu, D
        self.L[:k, :k] = L
        self.L[k:, :] = 0.0
        self.inW[:] = False
        self.inW[W] = True
        self.nW, self._pending = k, None
        return True

    def limit_iterations(self, k: int) -> None:
        self.iterations = int(min(max(k, 1), self.default_iterations))

    def _sense_now(self):
        sense = np.zeros(self.N, dtype=np.int32)
        k = self.nW
        sense[self.W[:k]] = np.where(self.side[:k] < 0, ACTIVE | LOWER, ACTIVE)
        return sense

    def _rebuild(self, sense, dl, du) -> None:
        self.inW[:] = False
        self.L[:] = 0.0
        self.nW = _load(self.Mp, self.Mi, self.Mx, sense.astype(np.int64), dl, du, self.W,
                        self.side, self.eqW, self.inW, self.L, self.D, self.scratch,
                        self.sing_tol)

    def solve(self, f, bl, bu, sense, stop: float = np.inf) -> QPAnswer:
        """``stop``: an objective value 0.5 x'Hx + f'x at which a dual iterate may end the solve
        (flag 2, its multipliers and the Lagrangian's minimiser x, which is not feasible; the
        next solve continues from it), for a caller that only needs a bound above it."""
        v, dl, du = self.v, self.dl, self.du
        if not _sides(*self._Rt, f, self.Mp, self.Mi, self.Mx, bl, bu, self.norm, v, dl, du):
            return QPAnswer(-1, None, None, 0)  # crossed sides, left to the node solver's checks
        if sense is None:
            sense = self._pending
        self._pending = None
        if sense is not None:
            self._rebuild(np.asarray(sense), dl, du)
            self.mu[:] = 0.0
        else:
            self.nW = _keep(dl, du, self.W, self.side, self.eqW, self.mu, self.nW, self.L,
                            self.D, self.inW, self.work)
        flag, self.nW, it = ldp_solve(self.Mp, self.Mi, self.Mx, dl, du, self.W, self.side,
                                      self.eqW, self.mu, self.nW, self.L, self.D, self.inW, self.w,
                                      self.iterations, self.primal_tol, self.dual_tol,
                                      self.sing_tol, self.scratch, self.work, self.b, self.mustar,
                                      self.zf, self.ray, self.skip, self.mu_diverged,
                                      stop + 0.5 * float(v @ v) if stop < np.inf else np.inf)
        if flag == -1:  # the ray in x-space row multipliers (the node solver checks it)
            # the next solve starts from this working set with zero multipliers (always dual
            # feasible): an infeasible solve leaves them far off (|mu| 1e13 and more)
            self.mu[:] = 0.0
            return QPAnswer(flag, None, None, it, ray=self.ray[self.n:] / self.norm[self.n:])
        if flag not in (1, 2):
            return QPAnswer(flag, None, None, it)
        x, lam = np.empty(self.n), np.empty(self.N)
        _primal_dual(*self._R, self.w, v, self.W, self.side, self.mu, self.nW, self.norm, x, lam)
        return QPAnswer(flag, x, lam, it)
