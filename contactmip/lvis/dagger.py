"""DAgger rollouts (thesis 5.3.5): the learned controller and the expert take turns at random.

Per iteration a few rollouts start from ``q ~ q_sigma N(0, 1)``, ``v ~ sigma N(0, 1)`` with
``sigma`` cycling through ``(5, 0.5, 0.05)`` (reference-facts section 4). At every step the
expert (the MIQP of eq. 5.4) makes one interval sample at the current state, the learned LVIS
controller proposes its input, one of the two inputs is applied at random, and the re-linearised
plant advances one MPC step ``h``. A rollout stops after ``steps`` steps, when
``|theta| > theta_max`` (pi/4), or when the plant or the one-step problem fails.

A rollout is a pure function of its task (initial state, seed, net weights, config), up to the
solver's time limit, so a rollout interrupted before its shard was written is redone on resume.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactmip.contact import ContactError, LCPFailure, PenetrationError, Simulator

from .collect import model_by_name
from .controllers import lvis_controller
from .errors import NoContactModeError, SampleCheckError
from .nets import NumpyMLP
from .sample import Sample, SampleConfig, make_sample


@dataclass(frozen=True)
class DaggerConfig:
    """Rollouts per iteration and their initial-state distribution (original's numbers)."""

    rollouts: int = 3
    steps: int = 100
    q_sigma: float = 0.5
    v_sigmas: tuple[float, ...] = (5.0, 0.5, 0.05)
    expert_prob: float = 0.5
    theta_max: float = np.pi / 4


def initial_state(cm, rng: np.random.Generator, q_sigma: float, v_sigma: float,
                  tries: int = 1000) -> np.ndarray:
    """A random state whose contact points are not inside a surface (redrawn until so)."""
    for _ in range(tries):
        x = np.concatenate([q_sigma * rng.standard_normal(cm.n), v_sigma * rng.standard_normal(cm.n)])
        x[: cm.n] = np.clip(x[: cm.n], cm.q_lo, cm.q_hi)
        if (cm.gaps(x) >= 0).all():
            return x
    raise PenetrationError(f"{cm.name}: no initial state outside the surfaces in {tries} draws")


@dataclass(frozen=True)
class RolloutTask:
    """One DAgger rollout; its samples form one shard named ``name``."""

    name: str
    x0: tuple[float, ...]
    seed: int
    learned: NumpyMLP
    config: SampleConfig = SampleConfig()
    dagger: DaggerConfig = DaggerConfig()
    model: str = "cartpole"
    iteration: int = 0
    rollout: int = 0

    def run(self) -> list[Sample]:
        cm, L = model_by_name(self.model)
        rng = np.random.default_rng(self.seed)
        learned = lvis_controller(cm, self.learned)
        plant = Simulator(cm, dt=cm.dt, relinearize=True)
        theta = 1  # index of the pole angle in the cart-pole state
        x, out = np.array(self.x0, float), []
        for k in range(self.dagger.steps):
            key = f"{self.name}-s{k:03d}"
            try:
                s = make_sample(cm, x, self.config, L, learned=learned, key=key)
            except SampleCheckError as err:  # a bug: keep it visible in the data, stop here
                out.append(_failed(cm, x, key, str(err), self))
                break
            s.iteration, s.rollout, s.step = self.iteration, self.rollout, k
            try:
                u_learned = learned(x)
            except NoContactModeError:
                u_learned = None
            expert = rng.random() < self.dagger.expert_prob or u_learned is None
            if expert and np.isfinite(s.u).all():
                u, s.applied = np.array(s.u), "expert"
            elif u_learned is not None:
                u, s.applied = u_learned, "learned"
            else:
                u = None
            out.append(s)
            if u is None:
                break
            try:
                x = plant.step(x, cm.clip_input(u), check_penetration=False).x_next
            except (ContactError, LCPFailure):
                break
            if abs(x[theta]) > self.dagger.theta_max or (cm.gaps(x) < -10 * cm.penetration_tol).any():
                break
        return out


def _failed(cm, x, key, message, task) -> Sample:
    from .sample import environment
    walls, mu = environment(cm)
    nan = float("nan")
    return Sample(key=key, x0=[float(v) for v in x], u=[nan] * cm.nu, J_lb=nan, J_ub=nan, gap=nan,
                  status="check_failed", solve_time=nan, nodes=0, backend=task.config.backend,
                  warm_start=message[:500], ws_lqr=nan, ws_learned=nan, resim_cost=nan,
                  model=cm.name, dt=float(cm.dt), N=int(task.config.N or cm.horizon),
                  Q=np.diag(cm.Q).tolist(), R=np.diag(cm.R).tolist(), walls=walls, mu=mu,
                  iteration=task.iteration, rollout=task.rollout)


def iteration_tasks(iteration: int, seed: int, learned: NumpyMLP, config: SampleConfig,
                    dagger: DaggerConfig, model: str = "cartpole") -> list[RolloutTask]:
    """The rollouts of one iteration; their initial states and seeds depend only on
    ``(seed, iteration, rollout)``, so a resumed run regenerates the same tasks."""
    cm, _ = model_by_name(model)
    tasks = []
    for r in range(dagger.rollouts):
        ss = np.random.SeedSequence([seed, iteration, r])
        rng = np.random.default_rng(ss)
        sigma = dagger.v_sigmas[r % len(dagger.v_sigmas)]
        x0 = initial_state(cm, rng, dagger.q_sigma, sigma)
        tasks.append(RolloutTask(f"it{iteration:04d}-r{r:02d}", tuple(float(v) for v in x0),
                                 int(rng.integers(2**31)), learned, config, dagger, model,
                                 iteration, r))
    return tasks
