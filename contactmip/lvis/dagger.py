"""DAgger rollouts (thesis 5.3.5): the learned controller and the expert take turns at random.

Per iteration a few rollouts start from ``q = q* + q_sigma N(0, 1)``, ``v = sigma N(0, 1)``
(LearningMPC.jl's ``randomize!``) with ``sigma`` cycling through ``v_sigmas`` over the rollouts,
``(5, 0.5, 0.05)`` for the cart-pole; ``pushed`` limits the velocity noise to some joints and
``sigma_ramp`` grows it with the iteration (:meth:`DaggerConfig.for_model` gives the humanoid's
pushes of 5.4.2). At every step the
expert (the MIQP of eq. 5.4) makes one interval sample at the current state (warm-started
also from its previous sample's plan one step on, ``sample.ShiftedPlan``), the learned LVIS
controller proposes its input, one of the two inputs is applied at random, and the re-linearised
plant advances one MPC step ``h``. A rollout stops after ``steps`` steps, when
the model's tilt joint is more than ``theta_max`` (pi/4) from nominal, when a contact is deeper
than the model's ``penetration_tol``, or when the plant or the one-step problem fails.

A rollout is a pure function of its task (initial state, seed, net weights, config), up to the
solver's time limit, so a rollout interrupted before its shard was written is redone on resume.
Given a deadline, a rollout stops before the first step that would start after it and returns
the samples made so far with a :class:`Resume` (the step, the state and the random generator's
state to go on from); a task carrying that ``resume`` continues the rollout exactly there, so a
rollout cut by the time budget loses nothing and repeats nothing.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from contactmip.contact import (ContactError, LCPFailure, PenetrationError, Simulator,
                                StateBoundsError, params)
from contactmip.contact.spec import learning_setup
from contactmip.errors import InputError

from .collect import model_by_name
from .controllers import lvis_controller
from .errors import NoContactModeError, SampleCheckError
from .nets import Conditioned, NumpyMLP
from .sample import Plan, Sample, SampleConfig, is_int, is_number, make_sample_and_plan


@dataclass(frozen=True)
class DaggerConfig:
    """Rollouts per iteration and their initial-state distribution (defaults: the original's
    cart-pole, 5.4.1)."""

    rollouts: int = 3
    steps: int = 100
    q_sigma: float = 0.5
    v_sigmas: tuple[float, ...] = (5.0, 0.5, 0.05)  # rollout r draws with v_sigmas[r % len]
    expert_prob: float = 0.5
    theta_max: float = np.pi / 4
    pushed: tuple[str, ...] = ()  # joints whose velocities get the noise; () = every joint
    sigma_ramp: int = 0  # noise grows linearly to v_sigmas at iteration sigma_ramp - 1; 0: at once
    onestep_time_limit: float | None = None  # s per tick of the learned one-step MIQP

    @classmethod
    def for_model(cls, model: str, **changes) -> "DaggerConfig":
        """The DAgger set-up a model file declares in its ``[dagger]`` table (a shipped name or
        a file; the humanoid's: velocity pushes of the base, 3 rollouts of 25 steps, sigma
        growing 0.3 per iteration to 3, thesis 5.4.2 and LearningMPC.jl), the cart-pole's
        defaults for the fields it does not set, then ``changes``."""
        return replace(cls(**learning_setup(model)[0]), **changes)

    def to_dict(self) -> dict:
        """Fields as JSON values; the pushes' fields only when set, so runs made before them
        (the shipped cart-pole's provenance) stay equal."""
        d = asdict(self)
        for k in ("pushed", "sigma_ramp", "onestep_time_limit"):
            if d[k] == getattr(DaggerConfig, k):
                del d[k]
        return d

    def sigma(self, iteration: int, rollout: int) -> float:
        """The velocity noise of one rollout."""
        s = self.v_sigmas[rollout % len(self.v_sigmas)]
        return s if self.sigma_ramp == 0 else s * min(1.0, (iteration + 1) / self.sigma_ramp)

    def pushed_joints(self, cm) -> np.ndarray:
        """Indices in ``v`` of the pushed joints (all for ``pushed == ()``)."""
        names = cm.robot.joint_names
        bad = [p for p in self.pushed if p not in names]
        if bad:
            raise InputError(f"DAgger pushed joints {bad} are not joints of {cm.name} "
                             f"({', '.join(names)})")
        return np.array([names.index(p) for p in self.pushed] if self.pushed else range(cm.n))

    def __post_init__(self):
        # JSON gives lists back: store tuples, so a stored config equals the one it came from
        object.__setattr__(self, "v_sigmas", tuple(self.v_sigmas))
        object.__setattr__(self, "pushed", tuple(self.pushed))
        p = self.pushed
        if not all(isinstance(j, str) for j in p) or len(set(p)) != len(p):
            raise InputError(f"DAgger pushed must name joints, once each, not {self.pushed!r}")
        if not (is_int(self.sigma_ramp) and self.sigma_ramp >= 0):
            raise InputError(f"DAgger sigma_ramp must be an integer >= 0, not {self.sigma_ramp!r}")
        t = self.onestep_time_limit
        if t is not None and not (is_number(t) and t > 0):
            raise InputError(f"DAgger onestep_time_limit must be None or a number > 0 s, not {t!r}")
        for name in ("rollouts", "steps"):
            v = getattr(self, name)
            if not (is_int(v) and v >= 1):
                raise InputError(f"DAgger {name} must be an integer >= 1, not {v!r}")
        sigmas = (self.q_sigma, *self.v_sigmas)
        if not self.v_sigmas or not all(is_number(v) and v >= 0 for v in sigmas):
            raise InputError("DAgger q_sigma and v_sigmas must be numbers >= 0 (at least one "
                             "v_sigma)")
        if not (is_number(self.expert_prob) and 0 <= self.expert_prob <= 1):
            raise InputError(f"expert_prob must be in [0, 1], not {self.expert_prob!r}")
        if not (is_number(self.theta_max) and self.theta_max > 0):
            raise InputError(f"theta_max must be a number > 0, not {self.theta_max!r}")


@dataclass(frozen=True)
class Resume:
    """Where a rollout cut by a deadline goes on: its next step, the state there, the random
    generator's state (JSON of numpy's bit generator state) and the last sample's plan (the
    next sample's shifted warm start; None when it had none)."""

    step: int
    x: tuple[float, ...]
    rng: str
    plan: Plan | None = None

    def to_dict(self) -> dict:
        d = {"step": self.step, "x": list(self.x), "rng": self.rng}
        if self.plan is not None:
            d["plan"] = self.plan.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Resume":
        plan = Plan.from_dict(d["plan"]) if d.get("plan") is not None else None
        return cls(int(d["step"]), tuple(float(v) for v in d["x"]), str(d["rng"]), plan)


@dataclass
class Segment:
    """What one run of a rollout task made: its samples, and a :class:`Resume` when a deadline
    cut it (None when the rollout ended)."""

    samples: list[Sample]
    resume: Resume | None = None


def initial_state(cm, rng: np.random.Generator, q_sigma: float, v_sigma: float,
                  tries: int = 1000, pushed: np.ndarray | None = None) -> np.ndarray:
    """A random state ``(q* + q_sigma N, v)``, ``v = v_sigma N`` on the ``pushed`` joints (all
    by default) and 0 elsewhere, whose contact points are not inside a surface (redrawn until
    so)."""
    mask = np.ones(cm.n) if pushed is None else np.isin(np.arange(cm.n), pushed).astype(float)
    for _ in range(tries):
        x = np.concatenate([cm.x_star[: cm.n] + q_sigma * rng.standard_normal(cm.n),
                            mask * v_sigma * rng.standard_normal(cm.n)])
        x[: cm.n] = np.clip(x[: cm.n], cm.q_lo, cm.q_hi)
        if (cm.gaps(x) >= 0).all():
            return x
    raise PenetrationError(f"{cm.name}: no initial state outside the surfaces in {tries} draws")


@dataclass(frozen=True)
class RolloutTask:
    """One DAgger rollout (or, with ``resume``, the rest of one); its samples form one shard
    named ``name``."""

    name: str
    x0: tuple[float, ...]
    seed: int
    learned: NumpyMLP
    config: SampleConfig = SampleConfig()
    dagger: DaggerConfig = DaggerConfig()
    model: str = "cartpole"
    iteration: int = 0
    rollout: int = 0
    resume: Resume | None = None
    env: tuple = ()  # (parameter, value) pairs of this rollout's environment (5.5)

    def run(self, deadline: float | None = None) -> Segment:
        """The rollout (module doc); ``deadline`` is a ``time.time()`` after which no new step
        starts."""
        cm, L = model_by_name(self.model, self.env)
        rng = np.random.default_rng(self.seed)
        net = Conditioned(self.learned, tuple(v for _, v in self.env)) if self.env else self.learned
        learned = lvis_controller(cm, net, time_limit=self.dagger.onestep_time_limit)
        plant = Simulator(cm, dt=cm.dt, relinearize=True)
        x, out, first, plan = np.array(self.x0, float), [], 0, None
        if self.resume is not None:
            x, first, plan = np.array(self.resume.x, float), self.resume.step, self.resume.plan
            rng.bit_generator.state = json.loads(self.resume.rng)
        for k in range(first, self.dagger.steps):
            if deadline is not None and time.time() >= deadline:
                return Segment(out, Resume(k, tuple(float(v) for v in x),
                                           json.dumps(rng.bit_generator.state), plan))
            key = f"{self.name}-s{k:03d}"
            try:
                s, plan = make_sample_and_plan(cm, x, self.config, L, learned=learned, key=key,
                                               previous=plan)
            except SampleCheckError as err:  # a bug: keep it visible in the data, stop here
                out.append(_failed(cm, x, key, str(err), self))
                break
            except StateBoundsError:  # outside the MIQP's own bounds (a joint past its box):
                break                 # no sample starts there, and the rollout ends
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
            x = None if u is None else advance(cm, plant, x, u, self.dagger.theta_max)
            if x is None:
                break
        return Segment(out)


def advance(cm, plant: Simulator, x, u, theta_max: float) -> np.ndarray | None:
    """One plant step of a rollout: the next state, or None where the rollout ends (module doc:
    the plant fails, the tilt passes ``theta_max``, or a contact is deeper, or a joint further
    past its limit, than the model's tolerances, which the sample refuses as a start)."""
    try:
        x = cm.check_state(plant.step(x, cm.clip_input(u), check_penetration=False).x_next)
    except (ContactError, LCPFailure):
        return None
    tilted = cm.tilt is not None and abs(x[cm.tilt] - cm.x_star[cm.tilt]) > theta_max
    return None if tilted or (cm.gaps(x) < -cm.penetration_tol).any() else x


def _failed(cm, x, key, message, task) -> Sample:
    from .sample import env_columns, environment
    walls, mu = environment(cm)
    nan = float("nan")
    return Sample(key=key, x0=[float(v) for v in x], u=[nan] * cm.nu, J_lb=nan, J_ub=nan, gap=nan,
                  status="check_failed", solve_time=nan, nodes=0, backend=task.config.backend,
                  warm_start=message[:500], ws_lqr=nan, ws_learned=nan, resim_cost=nan,
                  model=cm.name, dt=float(cm.dt), N=int(task.config.N or cm.horizon),
                  Q=np.diag(cm.Q).tolist(), R=np.diag(cm.R).tolist(), walls=walls, mu=mu,
                  iteration=task.iteration, rollout=task.rollout, **env_columns(cm))


def draw_env(cm, vary: tuple[str, ...], seed: int, iteration: int, rollout: int) -> tuple:
    """The environment of one rollout: each varied parameter uniform in its declared range
    (thesis 5.5: the wall distance from 0.5 to 2.0 m per DAgger iteration), from a stream of its
    own so the initial states do not depend on ``vary``."""
    if not vary:
        return ()
    rng = np.random.default_rng(np.random.SeedSequence([seed, iteration, rollout, 1]))
    out = []
    for name in vary:
        p = params.parameter(cm, name)
        out.append((name, float(rng.uniform(p.low, p.high))))
    return tuple(out)


def iteration_tasks(iteration: int, seed: int, learned: NumpyMLP, config: SampleConfig,
                    dagger: DaggerConfig, model: str = "cartpole",
                    vary: tuple[str, ...] = ()) -> list[RolloutTask]:
    """The rollouts of one iteration; their initial states, seeds and environments (the
    parameters in ``vary``, :func:`draw_env`) depend only on ``(seed, iteration, rollout)``, so
    a resumed run regenerates the same tasks."""
    base, _ = model_by_name(model)
    pushed = dagger.pushed_joints(base)
    tasks = []
    for r in range(dagger.rollouts):
        env = draw_env(base, vary, seed, iteration, r)
        cm, _ = model_by_name(model, env)
        ss = np.random.SeedSequence([seed, iteration, r])
        rng = np.random.default_rng(ss)
        x0 = initial_state(cm, rng, dagger.q_sigma, dagger.sigma(iteration, r), pushed=pushed)
        tasks.append(RolloutTask(f"it{iteration:04d}-r{r:02d}", tuple(float(v) for v in x0),
                                 int(rng.integers(2**31)), learned, config, dagger, model,
                                 iteration, r, env=env))
    return tasks
