"""Running independent tasks (samples, DAgger rollouts, evaluation runs) in parallel.

A task is a small frozen dataclass with a ``run()`` method and a ``name``; it carries plain data
only (states, configs, net weights as numpy arrays), so any process can run it. Executors:

- :class:`LocalPool` (the default): a process pool (``spawn``) of ``workers`` processes, or the
  calling process itself for ``workers == 1``;
- :class:`RayPool`: the same tasks as Ray remote functions on a cluster (``address="auto"`` joins
  a running one, ``"local"`` starts a local cluster of ``num_cpus``).

Both yield ``(task, result)`` as tasks finish. With a ``deadline`` (a ``time.time()``), each
task is run as ``task.run(deadline)`` and ends itself by then (a DAgger rollout returns what it
made so far, see :mod:`.dagger`); tasks still running ``grace`` seconds after the deadline are
terminated, and their work, committed nowhere, is redone on resume.
"""
from __future__ import annotations

import multiprocessing as mp
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from contactmip.contact import ContactModel, load_model, lqr, params
from contactmip.errors import InputError

from .sample import Sample, SampleConfig, make_sample

_CACHE: dict[tuple, tuple] = {}  # per process: (name, env) -> (ContactModel, LQR); immutable


def model_by_name(name: str, env: tuple = ()) -> tuple[ContactModel, object]:
    """The contact model (a shipped name or a model file, ``contact.load_model``) and its LQR,
    built once per process and environment; ``env`` holds ``(parameter, value)`` pairs
    (``contact.params.at``, thesis 5.5), () for the model file's environment."""
    key = (name, tuple((str(k), float(v)) for k, v in env))
    if key not in _CACHE:
        if env:
            base = model_by_name(name)[0]
            cm = params.at(base, **dict(key[1]))
        else:
            cm = load_model(name)
        _CACHE[key] = (cm, lqr(cm))
    return _CACHE[key]


@dataclass(frozen=True)
class SampleTask:
    """Independent samples from given states (one shard)."""

    name: str
    states: tuple[tuple[float, ...], ...]
    config: SampleConfig = SampleConfig()
    model: str = "cartpole"
    env: tuple = ()  # (parameter, value) pairs of the environment (model_by_name)

    def run(self) -> list[Sample]:
        cm, L = model_by_name(self.model, self.env)
        return [make_sample(cm, np.array(x), self.config, L, key=f"{self.name}-s{i:03d}")
                for i, x in enumerate(self.states)]


def _run(task, deadline=None):
    return task.run() if deadline is None else task.run(deadline)


def _overdue(deadline, grace) -> bool:
    return deadline is not None and time.time() > deadline + grace


class LocalPool:
    """Process pool executor (module doc); the worker processes live until :meth:`close` or a
    deadline, so one pool serves many calls of :meth:`run`. ``workers == 1`` runs the tasks in
    the calling process."""

    def __init__(self, workers: int = 2):
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
            raise InputError(f"workers must be an integer >= 1, not {workers!r}")
        self.workers = int(workers)
        self._pool = None

    def run(self, tasks: Iterable, deadline: float | None = None,
            grace: float = 0.0) -> Iterator[tuple]:
        tasks = list(tasks)
        if self.workers == 1:
            for t in tasks:
                if deadline is not None and time.time() > deadline:
                    return
                yield t, _run(t, deadline)
            return
        if self._pool is None:
            self._pool = mp.get_context("spawn").Pool(self.workers)
        pending = {i: self._pool.apply_async(_run, (t, deadline)) for i, t in enumerate(tasks)}
        try:
            while pending:
                done = [i for i, r in pending.items() if r.ready()]
                for i in done:
                    yield tasks[i], pending.pop(i).get()
                if not done:
                    if _overdue(deadline, grace):
                        return
                    time.sleep(0.05)
        finally:
            if pending:  # stopped early (deadline, Ctrl-C, a failed task): end the running work
                self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def describe(self) -> str:
        return f"local process pool, {self.workers} worker(s)"


class RayPool:
    """Ray executor (module doc). Workers need ``contactmip`` importable: the package's parent
    directory is put on their ``PYTHONPATH``."""

    def __init__(self, address: str = "auto", num_cpus: int | None = None):
        try:
            import ray
        except ImportError:
            raise InputError("Ray is not installed (pip install ray); run rollouts with "
                             "--workers instead") from None
        self.ray = ray
        self.address = address
        root = str(Path(__file__).resolve().parents[2])
        env = {"env_vars": {"PYTHONPATH": root}}
        self._owns = not ray.is_initialized()
        if self._owns:
            try:
                if address == "local":
                    ray.init(num_cpus=num_cpus, runtime_env=env, include_dashboard=False,
                             log_to_driver=False)
                else:
                    ray.init(address=address, runtime_env=env, log_to_driver=False)
            except (ConnectionError, ValueError, RuntimeError) as err:
                raise InputError(f"cannot join a Ray cluster at {address!r}: {err}") from None
        self._remote = ray.remote(num_cpus=1)(_run)

    def run(self, tasks: Iterable, deadline: float | None = None,
            grace: float = 0.0) -> Iterator[tuple]:
        tasks = list(tasks)
        refs = {self._remote.remote(t, deadline): t for t in tasks}
        try:
            while refs:
                ready, _ = self.ray.wait(list(refs), num_returns=1, timeout=0.5)
                for r in ready:
                    yield refs.pop(r), self.ray.get(r)
                if not ready and _overdue(deadline, grace):
                    return
        finally:
            for r in refs:
                self.ray.cancel(r, force=True)

    def describe(self) -> str:
        return f"Ray cluster at {self.address} ({int(self.ray.cluster_resources().get('CPU', 0))} CPUs)"

    def close(self) -> None:
        """Disconnect if this pool connected (the cluster itself keeps running unless it was
        the local one started here)."""
        if self._owns and self.ray.is_initialized():
            self.ray.shutdown()


def executor(workers: int = 2, ray_address: str | None = None):
    """A :class:`RayPool` when ``ray_address`` is given, else a :class:`LocalPool`."""
    return RayPool(ray_address) if ray_address else LocalPool(workers)
