"""Many polytopes' LPs as one block-separable LP: overlaps and the bounding box, checked against
the one-polytope-at-a-time answers (a Chebyshev-ball LP per pair, qhull vertices)."""
import numpy as np
import pytest

from contactmip.geometry import EmptyPolytopeError, Polytope, UnboundedPolytopeError
from contactmip.geometry.batch import bounding_box, overlap_graph, overlaps_and_box


def random_polytopes(rng, k, dim):
    out = []
    for _ in range(k):
        centre = rng.uniform(-3, 3, size=dim)
        out.append(Polytope.from_vertices(centre + rng.normal(scale=1.0, size=(4 * dim, dim))))
    return out


def pairwise_overlap(P, Q):
    try:
        P.intersection(Q).chebyshev_ball
        return True
    except EmptyPolytopeError:
        return False


@pytest.mark.parametrize("dim", [2, 3])
def test_overlap_graph_and_box_agree_with_one_lp_each(dim):
    rng = np.random.default_rng(dim)
    for _ in range(5):
        polys = random_polytopes(rng, 6, dim)
        adj = overlap_graph(polys)
        for r in range(6):
            assert adj[r, r]
            for s in range(r + 1, 6):
                assert adj[r, s] == adj[s, r] == pairwise_overlap(polys[r], polys[s])
        lo, hi = bounding_box(polys)
        V = np.vstack([P.vertices for P in polys])
        assert np.all(lo <= V.min(0)) and np.all(hi >= V.max(0))          # valid
        assert np.allclose(lo, V.min(0), atol=1e-4) and np.allclose(hi, V.max(0), atol=1e-4)
        both, box = overlaps_and_box(polys)              # the two LPs as one: the same answers
        assert (both == adj).all()
        assert np.allclose(box[0], lo, atol=1e-6) and np.allclose(box[1], hi, atol=1e-6)


def test_touching_boxes_overlap_and_separated_ones_do_not():
    a = Polytope.from_box([0, 0], [1, 1])
    touching = Polytope.from_box([1, 0], [2, 1])
    apart = Polytope.from_box([1.001, 0], [2, 1])
    assert overlap_graph([a, touching])[0, 1]
    assert not overlap_graph([a, apart])[0, 1]
    assert overlap_graph([a]).tolist() == [[True]]


def test_unbounded_and_empty_inputs_raise_typed_errors():
    half = Polytope(np.array([[1.0, 0.0]]), np.array([0.0]))
    with pytest.raises(UnboundedPolytopeError):
        bounding_box([Polytope.from_box([0, 0], [1, 1]), half])
    with pytest.raises(EmptyPolytopeError):
        bounding_box([])
    # an empty polytope overlaps nothing (the overlap LP stays feasible)
    empty = Polytope(np.array([[1.0, 0], [-1.0, 0]]), np.array([0.0, -1.0]))
    assert not overlap_graph([Polytope.from_box([0, 0], [1, 1]), empty])[0, 1]


def test_overlaps_and_box_fall_back_when_the_shared_lp_fails():
    """An unbounded or empty polytope leaves the box to bounding_box (None) and the overlaps
    to their own LP; fewer than two polytopes need no LP."""
    box = Polytope.from_box([0, 0], [1, 1])
    half = Polytope(np.array([[1.0, 0.0]]), np.array([0.5]))
    empty = Polytope(np.array([[1.0, 0], [-1.0, 0]]), np.array([0.0, -1.0]))
    for other, overlaps in ((half, True), (empty, False)):
        adj, bbox = overlaps_and_box([box, other])
        assert bbox is None and adj[0, 1] == overlaps
    adj, bbox = overlaps_and_box([box])
    assert adj.tolist() == [[True]] and bbox is None
