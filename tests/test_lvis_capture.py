"""The zero-step capture region (Fig. 5-12) of the planar humanoid: properties and a hand
computation from the URDF's numbers, independent of Pinocchio."""
import numpy as np
import pytest

from contactmip.contact import load_model
from contactmip.errors import InputError
from contactmip.lvis.capture import capture, capture_region, humanoid_grid
from contactmip.viz.capture import _boundary, _edges
from contactmip.viz.capture import capture_region as draw


@pytest.fixture(scope="module")
def cm():
    return load_model("humanoid")


@pytest.fixture(scope="module")
def region(cm):
    return capture_region(cm, *humanoid_grid())


def hand_icp(vl, w):
    """The ICP from the URDF's bodies at the nominal posture (base (0, 0.82), legs 0.82 m,
    arms 0.2 rad and 0.7 m, hand COM 0.2 m back, foot COM 0.2375 m up), by planar kinematics."""
    base = np.array([0.0, 0.82])
    a = 0.2
    bodies = [(1.0, base + [0, 0.3], 0.039)]  # mass, COM (y, z), I_xx
    for s in (1, -1):
        shoulder = base + [s * 0.3, 0.45]
        bodies.append((0.05, shoulder + 0.5 * np.array([s * np.sin(a), -np.cos(a)]), 0.0039))
        bodies.append((0.2, base + [s * 0.11, -0.82 + 0.2375], 0.008))
    m = sum(b[0] for b in bodies)
    c = sum(b[0] * b[1] for b in bodies) / m
    k = 0.0
    mv = np.zeros(2)
    for mi, p, I in bodies:
        r = p - base
        v = np.array([vl - w * r[1], w * r[0]])  # (w e_x) x r in the y-z plane
        d = p - c
        k += I * w + mi * (d[0] * v[1] - d[1] * v[0])
        mv += mi * v
    omega = np.sqrt(9.81 / c[1])
    return c[0] + (mv[0] / m - k / (m * c[1])) / omega


def test_matches_hand_computation(cm, region):
    v, w = humanoid_grid()
    hand = np.array([[abs(hand_icp(a, b)) <= 0.11 for b in w] for a in v])
    assert (hand == region).all()
    x = cm.x_star.copy()
    x[cm.n], x[cm.n + 2] = 0.7, -1.3
    assert capture(cm, x).point == pytest.approx(hand_icp(0.7, -1.3), abs=1e-9)
    assert region.mean() == pytest.approx(0.23, abs=0.03)  # the original's numbers: about 23 %


def test_zero_velocity_captured(cm):
    c = capture(cm, cm.x_star)
    assert c.captured and c.point == pytest.approx(0.0, abs=1e-12)
    assert c.support == pytest.approx((-0.11, 0.11))
    assert c.mass == pytest.approx(1.5)


def test_symmetric(region):
    # the model is mirror-symmetric about y = 0 (the wall plays no part): (v, w) -> (-v, -w)
    assert (region == region[::-1, ::-1]).all()


def test_monotone_and_contiguous(region):
    mid = region.shape[0] // 2
    for line in (region[:, mid], region[mid, :]):
        for k in range(1, mid + 1):  # captured at |s| implies captured at every smaller |s|
            assert not line[mid + k] or line[mid + k - 1]
            assert not line[mid - k] or line[mid - k + 1]
    for line in list(region) + list(region.T):  # the ICP is affine in each velocity
        idx = np.flatnonzero(line)
        assert idx.size == 0 or idx.size == idx[-1] - idx[0] + 1


def test_bad_input(cm):
    with pytest.raises(InputError, match="lqr_contacts"):
        capture(load_model("cartpole"), np.zeros(4))
    with pytest.raises(InputError, match="angular_joint"):
        capture_region(cm, [0.0], [0.0], angular_joint=99)
    with pytest.raises(InputError, match="finite"):
        capture_region(cm, [np.nan], [0.0])


def test_figure(tmp_path, region):
    v, w = humanoid_grid()
    one = np.zeros((3, 4), bool)
    one[1, 2] = True
    assert len(_boundary(one, _edges(np.arange(3.0)), _edges(np.arange(4.0)))) == 4
    # every boundary segment separates an inside cell from an outside one (or the border)
    pairs = np.sum(region[1:] != region[:-1]) + np.sum(region[:, 1:] != region[:, :-1]) \
        + region[[0, -1]].sum() + region[:, [0, -1]].sum()
    assert len(_boundary(region, _edges(v), _edges(w))) == pairs
    out = draw(v, w, {"LQR": region, "LVIS": np.ones_like(region)}, region, tmp_path / "f.png")
    assert out.stat().st_size > 0
    with pytest.raises(InputError, match="shape"):
        draw(v, w, {"LQR": region[:3]}, region, tmp_path / "g.png")
