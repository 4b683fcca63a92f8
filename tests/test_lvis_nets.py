"""Nets and losses (thesis 5.3.3): the hinge of eq. 5.10 by hand, a 1-D toy with known intervals,
the numpy gradient used online, and save/load without pickle."""
import numpy as np
import torch

import pytest

from contactmip.errors import InputError
from contactmip.lvis.nets import (MLP, PRIOR_FLOOR, TrainConfig, Trainer, hinge_interval, load,
                                  model_input_scaling, sample_loss, save)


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


def test_numpy_gradient_matches_autograd_with_a_shift_and_a_prior():
    """J = q exp(z), q the quadratic prior (+ PRIOR_FLOOR): value and gradient in numpy as by
    autograd; with z = 0 the net is the prior itself; the log loss sees log J."""
    torch.manual_seed(4)
    rng = np.random.default_rng(5)
    net = MLP(3, 1, (8, 8))
    net.set_inputs(rng.normal(size=3), rng.uniform(0.5, 2.0, 3))
    M = rng.normal(size=(3, 3))
    net.set_prior(rng.normal(size=3), M @ M.T)
    f = net.numpy()
    for x in rng.normal(size=(5, 3)) * 2:
        xt = torch.tensor(x, requires_grad=True)
        y = net(xt[None])[0, 0]
        y.backward()
        v, g = f.value_and_grad(x)
        assert np.isclose(v, float(y.detach()), rtol=1e-12)
        assert np.isclose(float(f(x)[0]), v, rtol=1e-12)
        assert np.allclose(g, xt.grad.numpy(), rtol=1e-10, atol=1e-12)
        with torch.no_grad():
            assert float(net.log_value(xt[None])[0, 0]) == pytest.approx(np.log(v), rel=1e-12)
    with torch.no_grad():
        net.layers[-1].weight.zero_()
        net.layers[-1].bias.zero_()
    x = rng.normal(size=3)
    d = x - net.prior_at.numpy()
    q = d @ M @ M.T @ d + PRIOR_FLOOR
    with torch.no_grad():
        assert float(net(torch.as_tensor(x)[None])[0, 0]) == pytest.approx(q, rel=1e-12)
    assert f.value_and_grad(x)[0] != pytest.approx(q)  # the numpy copy was taken before
    v, g = net.numpy().value_and_grad(x)
    assert v == pytest.approx(q, rel=1e-12) and np.allclose(g, 2 * M @ M.T @ d)
    with pytest.raises(ValueError, match="semidefinite"):
        MLP(3, 1).set_prior(np.zeros(3), -np.eye(3))
    with pytest.raises(InputError, match="scales"):
        TrainConfig(prior="lqr")  # needs the model's input scales


def test_a_prior_net_learns_costs_over_six_decades():
    """The log hinge: intervals from 1e-3 to 1e3 times a quadratic prior, each met within
    its own relative width (the linear output would need one scale for all)."""
    rng = np.random.default_rng(11)
    x = rng.uniform(-1, 1, (400, 2))
    q = (x ** 2).sum(1)
    factor = 10.0 ** (3 * x[:, 0])  # 1e-3 .. 1e3 across the box
    T = np.stack([0.8 * q * factor, 1.25 * q * factor], 1)
    val = rng.random(400) < 0.2
    torch.manual_seed(12)
    net = MLP(2, 1, (24, 24))
    net.set_inputs(np.zeros(2), np.ones(2))
    net.set_prior(np.zeros(2), np.eye(2))
    tr = Trainer(net, "interval", TrainConfig(epochs=150, batch_size=16, lr=1e-2, scales="model",
                                               prior="lqr"))
    tr.fit(x, T, val, torch.Generator().manual_seed(0))
    with torch.no_grad():
        y = net(torch.as_tensor(x)).numpy()[:, 0]
    inside = (y >= 0.7 * T[:, 0]) & (y <= 1.4 * T[:, 1])
    assert inside[val].mean() > 0.9, inside[val].mean()


def test_model_scales_rescale_the_output_without_changing_the_function():
    """``scales="model"``: the output scale follows the data's median past a factor 2, with the
    last layer re-weighted (the same function to rounding) and a fresh Adam; within the factor
    nothing moves."""
    torch.manual_seed(6)
    rng = np.random.default_rng(7)
    X = rng.normal(size=(40, 4))
    tr = Trainer(MLP(4), "interval", TrainConfig(scales="model", epochs=1))
    tr.fit(X, np.c_[np.zeros(40), np.full(40, 0.01)], np.zeros(40, bool), torch.Generator())
    net = tr.net
    assert float(net.out_scale[0]) == pytest.approx(0.01)
    Xt = torch.as_tensor(X)
    with torch.no_grad():
        before = net(Xt).clone()
    assert not net.rescale_output(np.full((40, 1), 0.019))  # within the factor: kept
    assert net.rescale_output(np.full((40, 1), 5.0))
    assert float(net.out_scale[0]) == pytest.approx(5.0)
    with torch.no_grad():
        assert torch.allclose(net(Xt), before, rtol=1e-12, atol=1e-15)
    old = tr.opt
    tr.fit(X, np.c_[np.zeros(40), np.full(40, 500.0)], np.zeros(40, bool), torch.Generator())
    assert tr.opt is not old and float(net.out_scale[0]) == pytest.approx(500.0)


def test_model_input_scaling_is_the_models_box():
    from contactmip.lvis.collect import model_by_name
    cm, _ = model_by_name("cartpole")
    shift, scale = model_input_scaling(cm, [(0.5, 2.0)])
    assert np.array_equal(shift, [0, 0, 0, 0, 1.25])
    assert np.allclose(scale, [1.0, 1.0, cm.v_max[0], cm.v_max[1], 0.75])
    with pytest.raises(InputError, match="scales"):
        TrainConfig(scales="data")
    with pytest.raises(InputError, match="prior"):
        TrainConfig(prior="mpc")
    assert "scales" not in TrainConfig().to_dict() and "prior" not in TrainConfig().to_dict()
    assert TrainConfig(**TrainConfig(scales="model", prior="lqr").to_dict()).prior == "lqr"


def test_a_state_saved_without_shift_or_prior_loads_as_before():
    torch.manual_seed(8)
    net = MLP(4)
    net.set_scales(np.random.default_rng(9).normal(size=(10, 4)), np.ones((10, 1)))
    old = {k: v for k, v in net.state_dict().items()
           if k not in ("in_shift", "prior_at", "prior_S", "has_prior")}
    back = MLP(4)
    back.load_state_dict(old)
    X = torch.as_tensor(np.random.default_rng(10).normal(size=(6, 4)))
    with torch.no_grad():
        assert torch.equal(back(X), net(X))
    from contactmip.lvis.nets import NumpyMLP
    f = NumpyMLP.from_state(old, net.hidden)
    assert f.prior_S is None and np.allclose(f(X[0].numpy()), net(X[:1]).detach().numpy()[0])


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
