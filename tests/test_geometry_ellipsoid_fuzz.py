"""Fuzz of the maximum-volume inscribed ellipsoid: every answer is re-verified here, apart from
the library's own certificate.

Polytopes: boxes cut by halfspaces (some redundant), slivers 1e-3 to 1e-8 thin in a random
direction, axis scales 1e-4 to 1e4, random normals, simplices; rotated, and moved off the origin
by up to 1e9 (no further than leaves 8 digits of their width). Frames: none (the Chebyshev ball),
a random ellipsoid inside, or the largest ellipsoid of the polytope cut further (IRIS's frame: an
optimal ellipsoid of a smaller polytope, touching some faces), plus the very polytopes and
frames IRIS hands over on random box worlds.

Checks, independent of the library: containment in exact integer arithmetic; the dual point's
cone and definiteness conditions, and its bound recomputed (determinants exact) with the
residual of A^T lam bounded by an LP (HiGHS); the volume never below the frame's.
"""
import math
import sys

import highspy
import numpy as np
import pytest

from contactmip.geometry import Ellipsoid, IrisOptions, Polytope, inscribed_ellipsoid, iris
from contactmip.geometry.worlds import free_points, random_boxes

EPS = np.finfo(float).eps
MAX_GAP = 1e-6


def rotation(rng, n):
    """A uniformly random orthogonal matrix (QR of a Gaussian one, signs fixed)."""
    Q, R = np.linalg.qr(rng.normal(size=(n, n)))
    return Q * np.sign(np.diag(R))


_HIGHS = highspy.Highs()
_HIGHS.setOptionValue("output_flag", False)
_HIGHS.setOptionValue("presolve", "off")               # its presolve failed on a few


def lp_min(c, A, b):
    """(min c^T y s.t. A y <= b, y free, and the minimiser) by HiGHS, one model reused."""
    m, n = A.shape
    inf = highspy.kHighsInf
    _HIGHS.clearModel()
    _HIGHS.addVars(n, np.full(n, -inf), np.full(n, inf))
    _HIGHS.changeColsCost(n, np.arange(n, dtype=np.int32), c)
    _HIGHS.addRows(m, np.full(m, -inf), b, m * n, np.arange(0, m * n, n, dtype=np.int32),
                   np.tile(np.arange(n, dtype=np.int32), m), A.ravel())
    _HIGHS.run()
    assert _HIGHS.getModelStatus() == highspy.HighsModelStatus.kOptimal, _HIGHS.getModelStatus()
    return _HIGHS.getInfo().objective_function_value, np.array(_HIGHS.getSolution().col_value)


def random_polytope(rng, n):
    """(kind, Polytope, a point inside) of one of the kinds in the module docstring."""
    kind = rng.choice(["box", "sliver", "scaled", "normals", "simplex"])
    inner = np.zeros(n)                                # `half`: a lower bound on the inradius
    if kind == "simplex":
        V = rng.normal(size=(n + 1, n))
        P = Polytope.from_vertices(V)
        inner = V.mean(axis=0)
        A0, b0, half = P.A, P.b, np.min(P.b - P.A @ inner)
    elif kind == "normals":                            # the last row makes them span
        A0 = rng.normal(size=(int(rng.integers(n + 1, 4 * n + 5)), n))
        A0 = np.vstack([A0, -A0.sum(axis=0)])
        b0 = np.ones(len(A0))
        half = 1 / np.linalg.norm(A0, axis=1).max()
    else:
        half = rng.uniform(0.2, 1.0, n)
        if kind == "sliver":
            half[rng.integers(n)] = 10 ** rng.uniform(-8, -3)
        elif kind == "scaled":
            half = 10 ** rng.uniform(-4, 4, n)
        cuts = rng.normal(size=(int(rng.integers(0, 6)), n))
        cuts /= np.linalg.norm(cuts, axis=1)[:, None]
        # a cut keeps a fraction u of the box's support in its direction (u > 1: redundant)
        u = rng.uniform(0.1, 1.5, len(cuts))
        A0 = np.vstack([np.eye(n), -np.eye(n), cuts])
        b0 = np.concatenate([half, half, u * (np.abs(cuts) @ half)])
    Q = rotation(rng, n) if kind != "scaled" or rng.random() < 0.5 else np.eye(n)
    A = A0 @ Q.T
    offset = np.zeros(n)
    if rng.random() < 0.4:
        far = 10 ** rng.uniform(0, 9)
        far = min(far, 1e-8 * 2 * np.min(half) / EPS)
        offset = far * rng.normal(size=n) / np.sqrt(n)
    return str(kind), Polytope(A, b0 + A @ offset), Q @ inner + offset


def random_frame(rng, P, c):
    """(label, frame, polytope of the frame) for P with c inside: None, a random ellipsoid
    about c, or the largest ellipsoid of P cut by 1 to 3 more halfspaces near c."""
    choice = rng.integers(3)
    n = P.dim
    if choice == 0:
        return "none", None, None
    room = P.b - P.A @ c
    if choice == 1:
        Q = rotation(rng, n)
        S = (Q * 10 ** rng.uniform(-2, 0, n)) @ Q.T
        theta = np.min(room / np.linalg.norm(P.A @ S, axis=1))
        return "random", Ellipsoid(theta * rng.choice([1.0, rng.uniform(0.3, 1.0)]) * S, c), None
    k = int(rng.integers(1, 4))
    a = rng.normal(size=(k, n))
    a /= np.linalg.norm(a, axis=1)[:, None]
    b = a @ c + room.min() * rng.uniform(0.2, 1, k)
    cut = Polytope(np.vstack([P.A, a]), np.concatenate([P.b, b]))
    return "cut", inscribed_ellipsoid(cut), cut


def exact(values):
    """Doubles as exact integers in units of 2^-1074 (every double is a multiple of it)."""
    out = []
    for x in np.ravel(values):
        p, q = float(x).as_integer_ratio()
        out.append(p << (1074 - (q.bit_length() - 1)))
    return out


def exact_slacks(P, d):
    """b_i - a_i^T d in units of 2^-2148, exactly."""
    dq = exact(d)
    return [(bi << 1074) - sum(a * x for a, x in zip(exact(row), dq))
            for row, bi in zip(P.A, exact(P.b))]


def check_inside_exactly(P, E):
    """||C a_i||^2 <= (b_i - a_i^T d)^2 with b_i - a_i^T d >= 0, in integer arithmetic."""
    n = P.dim
    Cq = exact(E.C)
    for row, s in zip(P.A, exact_slacks(P, E.d)):
        aq = exact(row)
        Ca = [sum(Cq[k * n + j] * aq[j] for j in range(n)) for k in range(n)]
        assert s >= 0 and sum(v * v for v in Ca) <= s * s, "the ellipsoid leaves its polytope"


def exact_logdet(M, bits):
    """log det of the integer matrix M (entries in units of 2^-bits), by fraction-free
    elimination (Bareiss), which also checks M > 0 (every leading minor positive)."""
    n = len(M)
    M = [list(row) for row in M]
    previous = 1
    for k in range(n):
        assert M[k][k] > 0, "not positive definite"
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                M[i][j] = (M[i][j] * M[k][k] - M[i][k] * M[k][j]) // previous
        previous = M[k][k]
    return math.log(M[n - 1][n - 1]) - n * bits * math.log(2)


def exact_logdet_C(E):
    n = E.dim
    Cq = exact(E.C)
    return exact_logdet([Cq[k * n:(k + 1) * n] for k in range(n)], 1074)


def dual_bound(P, E):
    """The certificate's upper bound on the largest log det, recomputed: lam^T s + max over
    y in P - d of (-r^T y) - log det sym(W^T A) - n, with s = b - A d and the determinant
    exact, r = A^T lam; the max by HiGHS in the ellipsoid's frame, padded by its tolerance."""
    cert = E.certificate
    lam, W = cert.lam, cert.W
    m, n = P.A.shape
    assert lam.shape == (m,) and W.shape == (m, n)
    assert np.all(np.linalg.norm(W, axis=1) <= lam * (1 + 1e-12))
    Wq, Aq = exact(W), exact(P.A)                      # 2 sym(W^T A) in units of 2^-2148
    H2 = [[sum(Wq[i * n + j] * Aq[i * n + k] + Aq[i * n + j] * Wq[i * n + k] for i in range(m))
           for k in range(n)] for j in range(n)]
    logdet_H = exact_logdet(H2, 2148) - n * math.log(2)
    s = np.array([x / (1 << 2148) for x in exact_slacks(P, E.d)])
    r = P.A.T @ lam
    # max -r^T y over A y <= s, solved for y = C z in the ellipsoid's frame (well scaled)
    AC = P.A @ E.C
    k = np.linalg.norm(AC, axis=1)
    cost = E.C @ r
    size = np.linalg.norm(cost)
    worst = 0.0
    if size > 0:
        value, z = lp_min(cost / size, AC / k[:, None], s / k)
        worst = size * (max(-value, 0.0) + 1e-6 * (1 + np.abs(z).max()))
    return math.fsum(lam * s) + worst - logdet_H - n


def verify(P, E, frame=None):
    """Every property an answer must have; returns its verified gap."""
    check_inside_exactly(P, E)
    logdet = exact_logdet_C(E)
    gap = dual_bound(P, E) - logdet
    cert = E.certificate
    assert cert.margin >= 0 and cert.gap <= MAX_GAP
    assert gap <= MAX_GAP, f"the dual point bounds the gap by {gap:.3g} only"
    assert gap <= cert.gap + 1e-12, f"verified gap {gap:.3g} above the certified {cert.gap:.3g}"
    if frame is not None and frame.inside(P, 0.0):
        assert logdet >= exact_logdet_C(frame) - 1e-9                      # rounding
    return gap


def fuzz(seed, count):
    """Draw and verify `count` polytopes' ellipsoids (a cut polytope's frame counts as one);
    returns how many of each (kind, frame) were drawn."""
    rng = np.random.default_rng(seed)
    kinds, done, i = {}, 0, 0
    while done < count:
        kind, P, c = random_polytope(rng, 2 + i % 2)
        label, frame, cut = random_frame(rng, P, c)
        if cut is not None:
            verify(cut, frame)                         # a full answer of its own
            done += 1
        E = inscribed_ellipsoid(P, frame=frame)
        verify(P, E, frame)
        kinds[(kind, label)] = kinds.get((kind, label), 0) + 1
        done, i = done + 1, i + 1
    return kinds


def test_fuzz_random_polytopes_and_frames():
    kinds = fuzz(0, 1000)
    assert len(kinds) == 15                            # every kind with every frame was drawn


@pytest.mark.slow
def test_fuzz_random_polytopes_and_frames_long():
    fuzz(1, 20000)


def iris_calls(rng, worlds, dim, obstacles, seeds):
    """Every (polytope, frame, answer) that IRIS's ellipsoid step sees on random box worlds."""
    module = sys.modules["contactmip.geometry.iris"]
    seen = []

    def spy(P, options, frame=None):
        E = inscribed_ellipsoid(P, options, frame)
        seen.append((P, frame, E))
        return E

    original = module.inscribed_ellipsoid
    module.inscribed_ellipsoid = spy
    try:
        for _ in range(worlds):
            world = random_boxes(rng, obstacles, dim)
            obs = world.obstacle_set()
            for seed in free_points(world, obs, rng, seeds):
                iris(obs, seed, world.bounds, IrisOptions())
    finally:
        module.inscribed_ellipsoid = original
    return seen


@pytest.mark.parametrize("dim,obstacles", [(2, 30), (3, 30)])
def test_every_iris_ellipsoid_step_is_verified(dim, obstacles):
    seen = iris_calls(np.random.default_rng(dim), 6, dim, obstacles, 4)
    assert sum(frame is not None for _, frame, _ in seen) >= 20
    for P, frame, E in seen:
        verify(P, E, frame)
