"""The learned cost-to-go and policy nets (thesis 5.3.3, 5.3.6), their losses and training.

Nets are Dense-ELU-Dense-ELU-linear (cart-pole 4-24-24-1). Inputs are divided by a fixed
per-state scale and the output multiplied by a fixed cost scale, both set once from the first
data the net is fitted on and stored with its weights (so resumed training and control see the
same function); with batch size 1 and Adam's default step, an unscaled linear output would need
~1e6 steps to reach cart-pole costs of 1e3.

Losses, per sample ``(x, J_lb, J_ub)`` with prediction ``y``:

- interval (eq. 5.10): ``max(J_lb - y, 0) + max(y - J_ub, 0)`` (the double-sided L1 hinge),
- upper-bound only: ``|y - J_ub|``; lower-bound only: ``|y - J_lb|`` (baselines of 5.4.2),
- policy net: mean squared error on ``u``.

Weights are saved as a plain state dict plus JSON-able metadata and read back with
``torch.load(..., weights_only=True)``: no pickle of code.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from contactmip.contact.spec import learning_setup

LOSSES = ("interval", "upper", "lower", "mse")


class MLP(nn.Module):
    """``y = out_scale * L3(elu(L2(elu(L1(x / in_scale)))))``."""

    def __init__(self, n_in: int, n_out: int = 1, hidden: tuple[int, ...] = (24, 24)):
        super().__init__()
        self.n_in, self.n_out, self.hidden = int(n_in), int(n_out), tuple(int(h) for h in hidden)
        sizes = (self.n_in, *self.hidden, self.n_out)
        self.layers = nn.ModuleList(nn.Linear(a, b, dtype=torch.float64)
                                    for a, b in zip(sizes[:-1], sizes[1:]))
        self.register_buffer("in_scale", torch.ones(self.n_in, dtype=torch.float64))
        self.register_buffer("out_scale", torch.ones(self.n_out, dtype=torch.float64))
        self.register_buffer("scaled", torch.zeros((), dtype=torch.bool))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = x / self.in_scale
        for layer in self.layers[:-1]:
            h = nn.functional.elu(layer(h))
        return self.layers[-1](h) * self.out_scale

    def set_scales(self, X: np.ndarray, Y: np.ndarray) -> None:
        """Fix the input and output scales from data, once (later calls keep them)."""
        if bool(self.scaled):
            return
        s_in = np.maximum(np.std(X, axis=0), 1e-3)
        s_out = np.maximum(np.median(np.abs(Y), axis=0), 1e-3)
        self.in_scale.copy_(torch.as_tensor(s_in, dtype=torch.float64))
        self.out_scale.copy_(torch.as_tensor(np.broadcast_to(s_out, (self.n_out,)).copy(),
                                             dtype=torch.float64))
        self.scaled.fill_(True)

    def numpy(self) -> "NumpyMLP":
        """A copy of the weights as a numpy forward/gradient evaluator (for control ticks)."""
        return NumpyMLP.from_state(self.state_dict(), self.hidden)


@dataclass
class NumpyMLP:
    """Forward pass and input gradient of an :class:`MLP` in numpy: ~10 us per call, no autograd;
    picklable, so workers receive it as plain arrays."""

    W: list[np.ndarray]
    b: list[np.ndarray]
    in_scale: np.ndarray
    out_scale: np.ndarray

    @classmethod
    def from_state(cls, state: dict, hidden) -> "NumpyMLP":
        n = len(hidden) + 1
        W = [state[f"layers.{i}.weight"].detach().cpu().numpy().copy() for i in range(n)]
        b = [state[f"layers.{i}.bias"].detach().cpu().numpy().copy() for i in range(n)]
        return cls(W, b, state["in_scale"].cpu().numpy().copy(),
                   state["out_scale"].cpu().numpy().copy())

    def __call__(self, x) -> np.ndarray:
        h = np.asarray(x, float) / self.in_scale
        for W, b in zip(self.W[:-1], self.b[:-1]):
            a = W @ h + b
            h = np.where(a > 0, a, np.expm1(np.minimum(a, 0.0)))
        return (self.W[-1] @ h + self.b[-1]) * self.out_scale

    def value_and_grad(self, x) -> tuple[float, np.ndarray]:
        """``J(x)`` and ``dJ/dx`` of a scalar-output net."""
        h = np.asarray(x, float) / self.in_scale
        slopes = []
        for W, b in zip(self.W[:-1], self.b[:-1]):
            a = W @ h + b
            e = np.expm1(np.minimum(a, 0.0))
            h = np.where(a > 0, a, e)
            slopes.append(np.where(a > 0, 1.0, e + 1.0))
        y = float((self.W[-1] @ h + self.b[-1])[0] * self.out_scale[0])
        g = self.W[-1][0] * self.out_scale[0]
        for W, s in zip(reversed(self.W[:-1]), reversed(slopes)):
            g = (g * s) @ W
        return y, g / self.in_scale


@dataclass
class MirrorAveraged:
    """``(J(x) + J(-x)) / 2`` of a net: the even part, exact for a mirror-symmetric system such as
    the cart-pole (thesis 5.4.1), whose true cost-to-go is even; mirror augmentation makes the
    net nearly even, this makes it exactly so at two forward passes per call."""

    net: NumpyMLP

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, float)
        return 0.5 * (self.net(x) + self.net(-x))

    def value_and_grad(self, x) -> tuple[float, np.ndarray]:
        x = np.asarray(x, float)
        a, ga = self.net.value_and_grad(x)
        b, gb = self.net.value_and_grad(-x)
        return 0.5 * (a + b), 0.5 * (ga - gb)


@dataclass
class Conditioned:
    """A net of ``[x, theta]`` seen as a function of ``x`` alone at fixed environment parameters
    ``theta`` (thesis 5.5: the parameters are part of the net's input); the gradient is the
    ``x`` part. Wraps :class:`NumpyMLP` or :class:`MirrorAveraged` alike."""

    net: object
    theta: tuple[float, ...]

    def _input(self, x) -> np.ndarray:
        return np.concatenate([np.asarray(x, float), np.asarray(self.theta, float)])

    def __call__(self, x) -> np.ndarray:
        return self.net(self._input(x))

    def value_and_grad(self, x) -> tuple[float, np.ndarray]:
        y, g = self.net.value_and_grad(self._input(x))
        return y, g[: len(g) - len(self.theta)]


def at_env(nets: dict, theta) -> dict:
    """Every net of ``nets`` conditioned on ``theta`` (:class:`Conditioned`); unchanged for
    nets of the state alone (``theta == ()``)."""
    theta = tuple(float(t) for t in theta)
    return {k: Conditioned(v, theta) for k, v in nets.items()} if theta else dict(nets)


def hinge_interval(y: torch.Tensor, lb: torch.Tensor, ub: torch.Tensor) -> torch.Tensor:
    """Eq. 5.10 per sample: zero inside ``[lb, ub]``, the L1 distance to it outside."""
    return torch.relu(lb - y) + torch.relu(y - ub)


def sample_loss(kind: str, y: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Per-sample loss of ``kind`` (see module doc); ``target`` is ``[J_lb, J_ub]`` per row for the
    cost losses and ``u`` for ``"mse"``."""
    if kind == "interval":
        return hinge_interval(y[:, 0], target[:, 0], target[:, 1])
    if kind == "upper":
        return (y[:, 0] - target[:, 1]).abs()
    if kind == "lower":
        return (y[:, 0] - target[:, 0]).abs()
    if kind == "mse":
        return ((y - target) ** 2).mean(dim=1)
    raise ValueError(f"unknown loss {kind!r}; choose from {LOSSES}")


@dataclass(frozen=True)
class TrainConfig:
    """Training of one net. Defaults are LearningMPC.jl's (thesis 5.3.3): Adam with
    its default step, batch size 1, L2 1e-6, 50 epochs per DAgger iteration, 80/20 split."""

    epochs: int = 50
    batch_size: int = 1  # original; a larger minibatch trains much faster per epoch
    lr: float = 1e-3  # Adam default
    weight_decay: float = 1e-6  # the small L2 of the cart-pole
    val_frac: float = 0.2

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def for_model(cls, model: str, **changes) -> "TrainConfig":
        """The training set-up a model file declares in its ``[training]`` table (a shipped name
        or a file; the humanoid's: L2 1e-3 and 30 epochs per DAgger iteration, LearningMPC.jl's
        box-atlas set-up, thesis 5.4.2), the defaults for the fields it does not set, then
        ``changes``."""
        table = {k: v for k, v in learning_setup(model)[1].items() if k != "hidden"}  # RunConfig's
        return replace(cls(**table), **changes)


class Trainer:
    """A net, its loss kind and its Adam optimiser (scikit-learn style: ``fit`` learns).

    ``fit(X, T, generator)`` trains for ``config.epochs`` passes over the 80 % training split and
    returns the per-epoch mean training and validation losses. The split is fixed per sample
    key-hash (``split`` argument) so a sample never moves between the two sets across
    iterations.
    """

    def __init__(self, net: MLP, loss: str, config: TrainConfig = TrainConfig()):
        if loss not in LOSSES:
            raise ValueError(f"unknown loss {loss!r}; choose from {LOSSES}")
        self.net, self.loss, self.config = net, loss, config
        self.opt = torch.optim.Adam(net.parameters(), lr=config.lr,
                                    weight_decay=config.weight_decay)

    def fit(self, X: np.ndarray, T: np.ndarray, is_val: np.ndarray, generator: torch.Generator,
            epochs: int | None = None, progress=None) -> list[dict]:
        scale_target = T if self.loss == "mse" else T[:, 1:2]
        self.net.set_scales(X[~is_val], scale_target[~is_val])
        Xt, Tt = torch.as_tensor(X, dtype=torch.float64), torch.as_tensor(T, dtype=torch.float64)
        tr, va = np.flatnonzero(~is_val), np.flatnonzero(is_val)
        history, bs = [], max(1, int(self.config.batch_size))
        for _ in range(self.config.epochs if epochs is None else epochs):
            self.net.train()
            order = torch.as_tensor(tr)[torch.randperm(tr.size, generator=generator)]
            total = 0.0
            for start in range(0, order.numel(), bs):
                idx = order[start:start + bs]
                loss = sample_loss(self.loss, self.net(Xt[idx]), Tt[idx]).mean()
                self.opt.zero_grad(set_to_none=True)
                loss.backward()
                self.opt.step()
                total += float(loss.detach()) * idx.numel()
            rec = {"train": total / max(1, tr.size), "val": self.evaluate(Xt[va], Tt[va])}
            history.append(rec)
            if progress is not None:
                progress(rec)
        return history

    @torch.no_grad()
    def evaluate(self, X, T) -> float:
        if len(X) == 0:
            return float("nan")
        self.net.eval()
        X, T = torch.as_tensor(X, dtype=torch.float64), torch.as_tensor(T, dtype=torch.float64)
        return float(sample_loss(self.loss, self.net(X), T).mean())

    def state(self) -> dict:
        return {"net": self.net.state_dict(), "opt": self.opt.state_dict(), "loss": self.loss,
                "n_in": self.net.n_in, "n_out": self.net.n_out, "hidden": list(self.net.hidden),
                "config": self.config.to_dict()}

    @classmethod
    def from_state(cls, state: dict) -> "Trainer":
        net = MLP(state["n_in"], state["n_out"], tuple(state["hidden"]))
        net.load_state_dict(state["net"])
        tr = cls(net, state["loss"], TrainConfig(**state["config"]))
        tr.opt.load_state_dict(state["opt"])
        return tr


def save(obj: dict, path) -> Path:
    """Write a dict of tensors / plain values atomically (temporary name, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    tmp.replace(path)
    return path


def load(path) -> dict:
    """Read what :func:`save` wrote, without unpickling code (``weights_only=True``)."""
    return torch.load(Path(path), weights_only=True, map_location="cpu")


def load_net(path, key: str) -> MLP:
    """The net stored under ``key`` in a checkpoint written by :func:`save`."""
    return Trainer.from_state(load(path)[key]).net
