"""A Gymnasium-style environment on the contact simulator (no gymnasium dependency).

``reset(seed=None, options=None) -> (obs, info)`` and ``step(u) -> (obs, reward, terminated,
truncated, info)`` with the observation the full state ``x``, the reward the negative running
cost ``-dt (x' Q x + u' R u)`` about the nominal state (the evaluation cost of thesis 5.4), and
``terminated`` set when the LCP fails or a contact penetrates by more than 10x the model's
tolerance. Inputs beyond the effort limits raise :class:`InputLimitError` unless the env was
made with ``clip_inputs=True`` (then they are clipped, and ``info["clipped"]`` says so).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import LCPFailure
from .simulator import Simulator


@dataclass(frozen=True)
class Box:
    """Bounds of an action or observation space."""

    low: np.ndarray
    high: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        return self.low.shape

    def contains(self, a) -> bool:
        a = np.asarray(a, dtype=float)
        return a.shape == self.shape and bool(((a >= self.low) & (a <= self.high)).all())


class ContactEnv:
    """Episodes of ``seconds`` from the nominal state plus an optional velocity perturbation.

    ``reset(options={"x0": x})`` starts from a given state; otherwise the velocity is the
    nominal one plus ``init_sigma * N(0, 1)`` drawn from the generator seeded by ``reset``.
    """

    def __init__(self, model, dt: float = 0.01, seconds: float = 4.0, relinearize: bool = True,
                 init_sigma: float = 0.0, clip_inputs: bool = False):
        self.model = model
        self.sim = Simulator(model, dt=dt, relinearize=relinearize)
        self.dt = self.sim.dt
        self.max_steps = int(round(seconds / self.dt))
        self.init_sigma = float(init_sigma)
        self.clip_inputs = clip_inputs
        self.action_space = Box(model.u_lo.copy(), model.u_hi.copy())
        self.observation_space = Box(np.full(model.nx, -np.inf), np.full(model.nx, np.inf))
        self.rng = np.random.default_rng()
        self.x: np.ndarray | None = None
        self.steps = 0

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        options = options or {}
        if "x0" in options:
            x = self.model.check_state(options["x0"])
            self.model.check_penetration(x)
        else:
            x = self.model.x_star.copy()
            x[self.model.n:] += self.init_sigma * self.rng.standard_normal(self.model.n)
        if not self.sim.relinearize:
            self.sim.lcs = self.model.lcs(x, self.dt)
        self.x, self.steps = x, 0
        return x.copy(), {}

    def step(self, u):
        if self.x is None:
            raise RuntimeError("call reset() before step()")
        u = np.asarray(u, dtype=float)
        clipped = False
        if self.clip_inputs:
            uc = self.model.clip_input(u)
            clipped, u = bool((uc != u).any()), uc
        dx = self.x - self.model.x_star
        du = u - self.model.u_star
        reward = -self.dt * float(dx @ self.model.Q @ dx + du @ self.model.R @ du)
        info = {"clipped": clipped}
        try:
            s = self.sim.step(self.x, u, check_penetration=False)
        except LCPFailure as err:
            info["error"] = str(err)
            return self.x.copy(), reward, True, False, info
        self.x, self.steps = s.x_next, self.steps + 1
        info.update(w=s.w, z=s.z)
        terminated = bool((self.model.gaps(self.x) < -10 * self.model.penetration_tol).any())
        return self.x.copy(), reward, terminated, self.steps >= self.max_steps, info
