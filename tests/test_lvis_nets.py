"""Nets and losses (thesis 5.3.3): the hinge of eq. 5.10 by hand, a 1-D toy with known intervals,
the numpy gradient used online, and save/load without pickle."""
import numpy as np
import torch

from contactmip.lvis.nets import MLP, TrainConfig, Trainer, hinge_interval, load, sample_loss, save


def test_hinge_is_zero_inside_and_linear_outside():
    lb, ub = torch.tensor([1.0] * 5, dtype=torch.float64), torch.tensor([2.0] * 5, dtype=torch.float64)
    y = torch.tensor([0.25, 1.0, 1.5, 2.0, 3.5], dtype=torch.float64)
    assert hinge_interval(y, lb, ub).tolist() == [0.75, 0.0, 0.0, 0.0, 1.5]
    T = torch.stack([lb, ub], 1)
    assert sample_loss("upper", y[:, None], T).tolist() == [1.75, 1.0, 0.5, 0.0, 1.5]
    assert sample_loss("lower", y[:, None], T).tolist() == [0.75, 0.0, 0.5, 1.0, 2.5]


def test_net_trained_on_known_intervals_lands_inside_them():
    rng = np.random.default_rng(0)
    x = rng.uniform(-2, 2, (300, 1))
    mid = 3.0 * x[:, 0] ** 2 + 1.0
    T = np.stack([mid - 0.5, mid + 0.5 + np.abs(x[:, 0])], 1)  # intervals of varying width
    val = rng.random(300) < 0.2
    torch.manual_seed(0)
    tr = Trainer(MLP(1, 1, (24, 24)), "interval", TrainConfig(epochs=100, batch_size=16, lr=1e-2))
    hist = tr.fit(x, T, val, torch.Generator().manual_seed(0))
    assert hist[-1]["train"] < hist[0]["train"]
    with torch.no_grad():
        y = tr.net(torch.as_tensor(x)).numpy()[:, 0]
    inside = (y >= T[:, 0] - 0.05) & (y <= T[:, 1] + 0.05)
    assert inside.mean() > 0.95, inside.mean()
    assert inside[val].mean() > 0.9  # held-out intervals too


def test_numpy_gradient_matches_autograd():
    torch.manual_seed(1)
    net = MLP(4)
    net.set_scales(np.array([[1.0, 2, 3, 4], [-1, -2, -3, -4]]), np.array([[50.0], [70.0]]))
    f = net.numpy()
    for x in np.random.default_rng(2).normal(size=(5, 4)) * 3:
        xt = torch.tensor(x, requires_grad=True)
        y = net(xt[None])[0, 0]
        y.backward()
        v, g = f.value_and_grad(x)
        assert np.isclose(v, float(y.detach()), rtol=1e-12)
        assert np.allclose(g, xt.grad.numpy(), rtol=1e-10, atol=1e-12)


def test_save_and_load_round_trip_without_pickle(tmp_path):
    torch.manual_seed(3)
    tr = Trainer(MLP(4), "interval")
    X = np.random.default_rng(0).normal(size=(20, 4))
    tr.fit(X, np.c_[np.ones(20), 2 * np.ones(20)], np.zeros(20, bool), torch.Generator(), epochs=1)
    p = save({"cost": tr.state()}, tmp_path / "ck.pt")
    back = Trainer.from_state(load(p)["cost"])
    with torch.no_grad():
        assert torch.equal(back.net(torch.as_tensor(X)), tr.net(torch.as_tensor(X)))
    assert back.opt.state_dict()["state"][0]["step"] == tr.opt.state_dict()["state"][0]["step"]


def test_mirror_averaged_net_is_even_with_odd_gradient():
    from contactmip.lvis.nets import MirrorAveraged
    torch.manual_seed(4)
    m = MirrorAveraged(MLP(4).numpy())
    for x in np.random.default_rng(5).normal(size=(4, 4)):
        v, g = m.value_and_grad(x)
        v2, g2 = m.value_and_grad(-x)
        assert np.isclose(v, v2) and np.allclose(g, -g2)
        eps = 1e-6 * np.eye(4)
        fd = [(m(x + e)[0] - m(x - e)[0]) / 2e-6 for e in eps]
        assert np.allclose(g, fd, rtol=1e-5, atol=1e-7)
