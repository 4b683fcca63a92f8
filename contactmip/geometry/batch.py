"""Questions about many polytopes answered by one LP: each question is a block of a
block-separable LP, so one solve answers all of them (instead of one LP per pair or per axis)."""
from __future__ import annotations

import numpy as np

from .errors import EmptyPolytopeError, UnboundedPolytopeError
from .lp import solve_lp
from .polytope import Polytope

# two polytopes overlap when a point is within this of every face of both (faces are unit rows)
OVERLAP_TOL = 1e-7


def overlap_graph(polytopes: list[Polytope], tol: float = OVERLAP_TOL) -> np.ndarray:
    """(R, R) bool: polytopes r and s share a point (to ``tol``), touching included.

    One LP: for every pair, min t s.t. A_r x <= b_r + t, A_s x <= b_s + t, t >= -1; the pair
    overlaps iff t <= 0. The blocks share no variable, so the sum's optimum is each block's; each
    verdict is read from the returned point's own worst face (a witness), not the LP value."""
    lp, read = _overlap_lp(polytopes, tol)
    if lp is None:
        return read(None)
    status, z = solve_lp(*lp)
    if status == "infeasible":                        # only if some block is: t is free above
        raise EmptyPolytopeError("the overlap LP is infeasible: a region is empty")
    if status == "unbounded":                         # cannot happen with t >= -1
        raise UnboundedPolytopeError("the overlap LP is unbounded")
    return read(z)


def bounding_box(polytopes: list[Polytope], margin: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the smallest axis-aligned box holding every polytope, widened by
    ``margin`` (the LP's tolerance). One LP: max +-x_i over each polytope, 2n blocks per polytope.
    Raises UnboundedPolytopeError when a polytope is unbounded along an axis."""
    lp, read = _box_lp(polytopes, margin)
    status, z = solve_lp(*lp)
    if status == "unbounded":
        raise UnboundedPolytopeError("a polytope is unbounded along an axis: no bounding box")
    if status == "infeasible":
        raise EmptyPolytopeError("a polytope is empty: no bounding box")
    return read(z)


def overlaps_and_box(polytopes: list[Polytope]):
    """(overlap_graph, bounding_box or None) from one LP holding both block sets (one solver
    set-up instead of two). When that LP is not solved (a polytope empty, or unbounded along an
    axis), the overlaps come from their own LP and the box is None: ``bounding_box`` then raises
    what is wrong."""
    ov, read_ov = _overlap_lp(polytopes)
    if ov is None:                                    # fewer than two: no overlap LP to share
        return read_ov(None), None
    bx, read_bx = _box_lp(polytopes)
    split = ov[0].size
    nonneg = ov[3]
    status, z = solve_lp(np.concatenate([ov[0], bx[0]]), ov[1] + bx[1],
                         np.concatenate([ov[2], bx[2]]), nonneg)
    if status != "optimal":
        return overlap_graph(polytopes), None
    return read_ov(z[:split]), read_bx(z[split:])


def _overlap_lp(polytopes, tol=OVERLAP_TOL):
    """The overlap LP's (c, blocks, b, nonneg) and its reader (z -> adjacency); None for the
    LP when there is no pair."""
    R = len(polytopes)
    adj = np.eye(R, dtype=bool)
    pairs = [(r, s) for r in range(R) for s in range(r + 1, R)]
    if not pairs:
        return None, lambda z: adj
    n = polytopes[0].dim
    blocks = []
    for r, s in pairs:
        A = np.vstack([polytopes[r].A, polytopes[s].A])
        blocks.append(np.hstack([A, -np.ones((A.shape[0], 1))]))      # variables (x, t + 1)
    b = np.concatenate([np.concatenate([polytopes[r].b, polytopes[s].b]) - 1.0 for r, s in pairs])
    width = n + 1
    c = np.tile(np.r_[np.zeros(n), 1.0], len(pairs))

    first, second = np.array(pairs).T

    def read(z):
        X = z.reshape(len(pairs), width)[:, :n]
        worst = np.array([np.max(P.A @ X.T - P.b[:, None], axis=0) for P in polytopes])
        adj[first, second] = adj[second, first] = np.maximum(
            worst[first, np.arange(len(pairs))], worst[second, np.arange(len(pairs))]) <= tol
        return adj
    return (c, blocks, b, np.arange(len(pairs)) * width + n), read


def _box_lp(polytopes, margin=1e-6):
    """The bounding-box LP's (c, blocks, b) and its reader (z -> (lower, upper))."""
    if not polytopes:
        raise EmptyPolytopeError("no polytopes given")
    n = polytopes[0].dim
    dirs = np.vstack([np.eye(n), -np.eye(n)])
    blocks, b, c = [], [], []
    for P in polytopes:
        for d in dirs:
            blocks.append(P.A)
            b.append(P.b)
            c.append(-d)

    def read(z):
        X = z.reshape(len(polytopes), 2 * n, n)
        upper = np.einsum("pii->pi", X[:, :n]).max(axis=0)      # block (p, +e_i) maximises x_i
        lower = np.einsum("pii->pi", X[:, n:]).min(axis=0)
        scale = np.maximum(1.0, np.maximum(np.abs(upper), np.abs(lower)))
        return lower - margin * scale, upper + margin * scale
    return (np.concatenate(c), blocks, np.concatenate(b)), read
