"""The learned cost-to-go and policy nets (thesis 5.3.3, 5.3.6), their losses and training.

Nets are Dense-ELU-Dense-ELU-linear (cart-pole 4-24-24-1). Inputs are shifted and divided by
fixed per-state scales and the output multiplied by a cost scale, stored with the weights (so
resumed training and control see the same function); with batch size 1 and Adam's default step,
an unscaled linear output would need ~1e6 steps to reach cart-pole costs of 1e3. Two ways to
set them (``TrainConfig.scales``):

- ``"first"``: from the first data the net is fitted on, once (input std, median |target|);
- ``"model"``: inputs from the contact model (:func:`model_input_scaling`), the output scale
  re-derived at every fit from all the data and, where it moved by more than a factor 2, the
  last layer re-weighted so the net's function is unchanged (a run whose first pushes are small,
  such as the humanoid's ramp, otherwise freezes scales a thousand times too fine).

With ``TrainConfig.prior = "lqr"`` a cost net is the LQR cost-to-go times the learned factor,
``J(x) = q(x) exp(z(x))`` with ``q = (x - x*)' S (x - x*) + PRIOR_FLOOR``: the cost-to-go where
no contact changes (the LQR terminal cost of eq. 5.4), corrected by the net where the samples
say otherwise, and the losses taken on ``log J`` against ``log`` of the bounds (at least
``PRIOR_FLOOR``), LearningMPC.jl's ``log_interval_net`` hinge: a humanoid's costs span 1e-3 to
1e4, which no one output scale fits, and the factor keeps the LQR's gradient near nominal.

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
from contactmip.errors import InputError

LOSSES = ("interval", "upper", "lower", "mse")
SCALES = ("first", "model")
PRIORS = ("none", "lqr")
PRIOR_FLOOR = 1e-9  # cost units: q at the nominal state, and the least bound the log loss sees
LOG_MAX = 50.0  # the learned factor's exponent is clipped here (a cost e^50 times the LQR's)
RESCALE_RATIO = 2.0  # "model" scales: the output scale is re-derived past this factor


def model_input_scaling(cm, env=()) -> tuple[np.ndarray, np.ndarray]:
    """``(shift, scale)`` of a net's inputs from the contact model: the nominal state, and per
    position the half-range of its joint limits (at most 1 m or rad), per velocity its limit;
    then per environment parameter (``(low, high)`` pairs) the middle and half of its range."""
    half = np.minimum(0.5 * (np.asarray(cm.q_hi, float) - np.asarray(cm.q_lo, float)), 1.0)
    shift = [np.asarray(cm.x_star, float)] + [np.array([0.5 * (lo + hi)]) for lo, hi in env]
    scale = [half, np.asarray(cm.v_max, float)] + [np.array([0.5 * (hi - lo)]) for lo, hi in env]
    return np.concatenate(shift), np.concatenate(scale)


class MLP(nn.Module):
    """``z = out_scale * L3(elu(L2(elu(L1((x - in_shift) / in_scale)))))``; ``y = z``, or with a
    prior (:meth:`set_prior`) ``y = (d' prior_S d + PRIOR_FLOOR) exp(z)``, ``d = x - prior_at``."""

    def __init__(self, n_in: int, n_out: int = 1, hidden: tuple[int, ...] = (24, 24)):
        super().__init__()
        self.n_in, self.n_out, self.hidden = int(n_in), int(n_out), tuple(int(h) for h in hidden)
        sizes = (self.n_in, *self.hidden, self.n_out)
        self.layers = nn.ModuleList(nn.Linear(a, b, dtype=torch.float64)
                                    for a, b in zip(sizes[:-1], sizes[1:]))
        self.register_buffer("in_shift", torch.zeros(self.n_in, dtype=torch.float64))
        self.register_buffer("in_scale", torch.ones(self.n_in, dtype=torch.float64))
        self.register_buffer("out_scale", torch.ones(self.n_out, dtype=torch.float64))
        self.register_buffer("scaled", torch.zeros((), dtype=torch.bool))
        self.register_buffer("prior_at", torch.zeros(self.n_in, dtype=torch.float64))
        self.register_buffer("prior_S", torch.zeros(self.n_in, self.n_in, dtype=torch.float64))
        self.register_buffer("has_prior", torch.zeros((), dtype=torch.bool))

    def load_state_dict(self, state, *args, **kwargs):
        """Also a state saved before the shift and the prior existed (zero shift, no prior)."""
        state = dict(state)
        for name in ("in_shift", "prior_at", "prior_S", "has_prior"):
            state.setdefault(name, torch.zeros_like(getattr(self, name)))
        return super().load_state_dict(state, *args, **kwargs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z = self._z(x)
        if not bool(self.has_prior):
            return z
        return self._q(x) * torch.exp(torch.clamp(z, max=LOG_MAX))

    def log_value(self, x: torch.Tensor) -> torch.Tensor:
        """``log y`` of a net with a prior, without forming ``y`` (no underflow)."""
        return torch.log(self._q(x)) + torch.clamp(self._z(x), max=LOG_MAX)

    def _z(self, x: torch.Tensor) -> torch.Tensor:
        h = (x - self.in_shift) / self.in_scale
        for layer in self.layers[:-1]:
            h = nn.functional.elu(layer(h))
        return self.layers[-1](h) * self.out_scale

    def _q(self, x: torch.Tensor) -> torch.Tensor:
        d = x - self.prior_at
        return ((d @ self.prior_S) * d).sum(-1, keepdim=True) + PRIOR_FLOOR

    def set_prior(self, at: np.ndarray, S: np.ndarray) -> None:
        """The prior ``q = (x - at)' S (x - at) + PRIOR_FLOOR`` (a scalar net; ``S`` symmetric,
        positive semidefinite); the output scale stays 1 (the net's output is a log factor)."""
        at, S = np.asarray(at, float), np.asarray(S, float)
        if self.n_out != 1 or at.shape != (self.n_in,) or S.shape != (self.n_in, self.n_in) \
                or not (np.isfinite(at).all() and np.isfinite(S).all()) or not np.allclose(S, S.T) \
                or np.linalg.eigvalsh(0.5 * (S + S.T)).min() < -1e-9 * max(1.0, abs(S).max()):
            raise ValueError(f"a prior is for a scalar net: a point of {self.n_in} numbers and a "
                             f"symmetric positive semidefinite {self.n_in} x {self.n_in} matrix")
        self.prior_at.copy_(torch.as_tensor(at, dtype=torch.float64))
        self.prior_S.copy_(torch.as_tensor(0.5 * (S + S.T), dtype=torch.float64))
        self.has_prior.fill_(True)
        self.scaled.fill_(True)  # out_scale 1

    def set_scales(self, X: np.ndarray, Y: np.ndarray) -> None:
        """Fix the input and output scales from data, once (later calls keep them)."""
        if bool(self.scaled):
            return
        s_in = np.maximum(np.std(X, axis=0), 1e-3)
        self.in_scale.copy_(torch.as_tensor(s_in, dtype=torch.float64))
        self.out_scale.copy_(self._output_scale(Y))
        self.scaled.fill_(True)

    def _output_scale(self, Y: np.ndarray) -> torch.Tensor:
        """Median |Y| per output, at least 1e-3."""
        s = np.maximum(np.median(np.abs(Y), axis=0), 1e-3)
        return torch.as_tensor(np.broadcast_to(s, (self.n_out,)).copy(), dtype=torch.float64)

    def set_inputs(self, shift: np.ndarray, scale: np.ndarray) -> None:
        """Fix the input shift and scale (``"model"`` scales, before any fit)."""
        shift, scale = np.asarray(shift, float), np.asarray(scale, float)
        if shift.shape != (self.n_in,) or scale.shape != (self.n_in,) or not (
                np.isfinite(shift).all() and np.isfinite(scale).all() and (scale > 0).all()):
            raise ValueError(f"input shift and scale must be {self.n_in} finite numbers, the "
                             f"scales > 0")
        self.in_shift.copy_(torch.as_tensor(shift, dtype=torch.float64))
        self.in_scale.copy_(torch.as_tensor(scale, dtype=torch.float64))

    @torch.no_grad()
    def rescale_output(self, Y: np.ndarray) -> bool:
        """The output scale re-derived from data (median |Y| per output, at least 1e-3): set on
        the first call; later only where it moved by more than :data:`RESCALE_RATIO`, with the
        last layer divided by the same factor so the function is unchanged. True if it moved."""
        new = self._output_scale(Y)
        if not bool(self.scaled):
            self.out_scale.copy_(new)
            self.scaled.fill_(True)
            return False
        ratio = self.out_scale / new
        if float(torch.max(torch.maximum(ratio, 1.0 / ratio))) <= RESCALE_RATIO:
            return False
        last = self.layers[-1]
        last.weight.mul_(ratio[:, None])
        last.bias.mul_(ratio)
        self.out_scale.copy_(new)
        return True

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
    in_shift: np.ndarray | float = 0.0
    prior_at: np.ndarray | None = None  # the quadratic prior of MLP (None: none)
    prior_S: np.ndarray | None = None

    @classmethod
    def from_state(cls, state: dict, hidden) -> "NumpyMLP":
        n = len(hidden) + 1
        W = [state[f"layers.{i}.weight"].detach().cpu().numpy().copy() for i in range(n)]
        b = [state[f"layers.{i}.bias"].detach().cpu().numpy().copy() for i in range(n)]
        shift = state["in_shift"].cpu().numpy().copy() if "in_shift" in state else 0.0
        prior = bool(state["has_prior"]) if "has_prior" in state else False
        at, S = ((state["prior_at"].cpu().numpy().copy(), state["prior_S"].cpu().numpy().copy())
                 if prior else (None, None))
        return cls(W, b, state["in_scale"].cpu().numpy().copy(),
                   state["out_scale"].cpu().numpy().copy(), shift, at, S)

    def __call__(self, x) -> np.ndarray:
        h = (np.asarray(x, float) - self.in_shift) / self.in_scale
        for W, b in zip(self.W[:-1], self.b[:-1]):
            a = W @ h + b
            h = np.where(a > 0, a, np.expm1(np.minimum(a, 0.0)))
        y = (self.W[-1] @ h + self.b[-1]) * self.out_scale
        if self.prior_S is not None:
            d = np.asarray(x, float) - self.prior_at
            y = (d @ self.prior_S @ d + PRIOR_FLOOR) * np.exp(np.minimum(y, LOG_MAX))
        return y

    def value_and_grad(self, x) -> tuple[float, np.ndarray]:
        """``J(x)`` and ``dJ/dx`` of a scalar-output net."""
        h = (np.asarray(x, float) - self.in_shift) / self.in_scale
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
        g = g / self.in_scale
        if self.prior_S is not None:  # J = q e^z: dJ/dx = e^z dq/dx + J dz/dx
            d = np.asarray(x, float) - self.prior_at
            f = np.exp(min(y, LOG_MAX))
            J = float(d @ self.prior_S @ d + PRIOR_FLOOR) * f
            g = 2.0 * f * (self.prior_S @ d) + (J * g if y < LOG_MAX else 0.0)
            y = J
        return y, g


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
    scales: str = "first"  # how inputs and output are scaled: one of SCALES (module doc)
    prior: str = "none"  # a cost net's prior: one of PRIORS (module doc)

    def __post_init__(self):
        if self.scales not in SCALES:
            raise InputError(f"training scales must be one of {', '.join(SCALES)}, not "
                             f"{self.scales!r}")
        if self.prior not in PRIORS:
            raise InputError(f"training prior must be one of {', '.join(PRIORS)}, not "
                             f"{self.prior!r}")
        if self.prior != "none" and self.scales != "model":
            raise InputError(f"training prior {self.prior!r} needs scales = \"model\"")

    def to_dict(self) -> dict:
        """Fields as JSON values; ``scales`` and ``prior`` only when not the defaults, so runs
        made before them (the shipped cart-pole's provenance) stay equal."""
        d = asdict(self)
        for k in ("scales", "prior"):
            if d[k] == getattr(TrainConfig, k):
                del d[k]
        return d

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
        self.opt = self._adam()

    def _adam(self) -> torch.optim.Adam:
        return torch.optim.Adam(self.net.parameters(), lr=self.config.lr,
                                weight_decay=self.config.weight_decay)

    def fit(self, X: np.ndarray, T: np.ndarray, is_val: np.ndarray, generator: torch.Generator,
            epochs: int | None = None, progress=None) -> list[dict]:
        scale_target = T if self.loss == "mse" else T[:, 1:2]
        if self.config.scales == "first":
            self.net.set_scales(X[~is_val], scale_target[~is_val])
        elif not bool(self.net.has_prior) and self.net.rescale_output(scale_target[~is_val]):
            self.opt = self._adam()  # its moments were of the old last layer (a prior's z is a
            # log factor, scale 1)
        Xt, Tt = torch.as_tensor(X, dtype=torch.float64), torch.as_tensor(T, dtype=torch.float64)
        tr, va = np.flatnonzero(~is_val), np.flatnonzero(is_val)
        history, bs = [], max(1, int(self.config.batch_size))
        for _ in range(self.config.epochs if epochs is None else epochs):
            self.net.train()
            order = torch.as_tensor(tr)[torch.randperm(tr.size, generator=generator)]
            total = 0.0
            for start in range(0, order.numel(), bs):
                idx = order[start:start + bs]
                loss = self._losses(Xt[idx], Tt[idx]).mean()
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
        return float(self._losses(X, T).mean())

    def _losses(self, X: torch.Tensor, T: torch.Tensor) -> torch.Tensor:
        """Per-sample losses; a net with a prior's on ``log y`` against the bounds' logs (each
        at least PRIOR_FLOOR, module doc)."""
        if bool(self.net.has_prior):
            return sample_loss(self.loss, self.net.log_value(X),
                               torch.log(torch.clamp(T, min=PRIOR_FLOOR)))
        return sample_loss(self.loss, self.net(X), T)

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
