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
    R = len(polytopes)
    adj = np.eye(R, dtype=bool)
    pairs = [(r, s) for r in range(R) for s in range(r + 1, R)]
    if not pairs:
        return adj
    n = polytopes[0].dim
    blocks = []
    for r, s in pairs:
        A = np.vstack([polytopes[r].A, polytopes[s].A])
        blocks.append(np.hstack([A, -np.ones((A.shape[0], 1))]))      # variables (x, t + 1)
    b = np.concatenate([np.concatenate([polytopes[r].b, polytopes[s].b]) - 1.0 for r, s in pairs])
    width = n + 1
    c = np.tile(np.r_[np.zeros(n), 1.0], len(pairs))
    status, z = solve_lp(c, blocks, b,
                         nonneg=np.arange(len(pairs)) * width + n)
    if status == "infeasible":                        # only if some block is: t is free above
        raise EmptyPolytopeError("the overlap LP is infeasible: a region is empty")
    if status == "unbounded":                         # cannot happen with t >= -1
        raise UnboundedPolytopeError("the overlap LP is unbounded")
    for k, (r, s) in enumerate(pairs):
        x = z[k * width:k * width + n]
        worst = max(np.max(polytopes[r].A @ x - polytopes[r].b),
                    np.max(polytopes[s].A @ x - polytopes[s].b))
        adj[r, s] = adj[s, r] = worst <= tol
    return adj


def bounding_box(polytopes: list[Polytope], margin: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the smallest axis-aligned box holding every polytope, widened by
    ``margin`` (the LP's tolerance). One LP: max +-x_i over each polytope, 2n blocks per polytope.
    Raises UnboundedPolytopeError when a polytope is unbounded along an axis."""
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
    status, z = solve_lp(np.concatenate(c), blocks, np.concatenate(b))
    if status == "unbounded":
        raise UnboundedPolytopeError("a polytope is unbounded along an axis: no bounding box")
    if status == "infeasible":
        raise EmptyPolytopeError("a polytope is empty: no bounding box")
    X = z.reshape(len(polytopes), 2 * n, n)
    upper = np.einsum("pii->pi", X[:, :n]).max(axis=0)      # block (p, +e_i) maximises x_i
    lower = np.einsum("pii->pi", X[:, n:]).min(axis=0)
    scale = np.maximum(1.0, np.maximum(np.abs(upper), np.abs(lower)))
    return lower - margin * scale, upper + margin * scale
