"""A training run in a directory: config, dataset, checkpoints and logs; stop and resume freely.

Layout of ``RUN/``::

    config.json          the RunConfig (a resumed run must ask for the same one)
    data/                the Dataset: one Parquet shard per finished DAgger rollout
    checkpoint.pt        nets, Adam states, torch RNG state, next iteration, trained sample count
    logs/events.jsonl    one JSON line per finished rollout and per training round

:func:`train` loops over DAgger iterations (thesis 5.3.5): collect the iteration's rollouts in
parallel (each shard is committed when its rollout finishes), then train the cost-to-go net on
everything so far with the interval loss (eq. 5.10) and the policy net with MSE (5.3.6), then
checkpoint. Iteration ``i``'s rollouts use the nets of checkpoint ``i`` and their initial
states and seeds depend only on ``(seed, i, rollout)``, so after a crash or Ctrl-C the rollouts
whose shards exist are skipped, the others are redone, and nothing is lost or duplicated.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from .collect import model_by_name
from .dagger import DaggerConfig, iteration_tasks
from .dataset import Dataset, training_arrays
from .errors import RunDirError
from .nets import MLP, TrainConfig, Trainer, load, save
from .sample import SampleConfig

NETS = {"cost": ("interval", 1), "policy": ("mse", None), "upper": ("upper", 1),
        "lower": ("lower", 1)}


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run (defaults: the original's cart-pole setup)."""

    model: str = "cartpole"
    seed: int = 0
    sample: SampleConfig = SampleConfig()
    dagger: DaggerConfig = DaggerConfig()
    train: TrainConfig = TrainConfig()
    hidden: tuple[int, ...] = (24, 24)  # cart-pole 4-24-24-1
    mirror: bool = True  # (x, u) -> (-x, -u) augmentation (thesis 5.4.1)
    nets: tuple[str, ...] = ("cost", "policy")  # add "upper", "lower" for the baselines

    def to_dict(self) -> dict:
        d = asdict(self)
        d["sample"] = self.sample.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RunConfig":
        return cls(model=d["model"], seed=d["seed"], sample=SampleConfig.from_dict(d["sample"]),
                   dagger=DaggerConfig(**{**d["dagger"], "v_sigmas": tuple(d["dagger"]["v_sigmas"])}),
                   train=TrainConfig(**d["train"]), hidden=tuple(d["hidden"]),
                   mirror=d["mirror"], nets=tuple(d["nets"]))


class RunDir:
    """The files of one run (module doc)."""

    def __init__(self, path, config: RunConfig | None = None):
        self.path = Path(path)
        cfg_file = self.path / "config.json"
        if cfg_file.exists():
            stored = RunConfig.from_dict(json.loads(cfg_file.read_text()))
            if config is not None and config != stored:
                raise RunDirError(f"{self.path} was made with a different configuration; "
                                  f"use a new directory or the same options")
            self.config = stored
        elif config is None:
            raise RunDirError(f"{self.path} is not a run directory (no config.json)")
        else:
            self.path.mkdir(parents=True, exist_ok=True)
            tmp = cfg_file.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(config.to_dict(), indent=1))
            tmp.replace(cfg_file)
            self.config = config
        (self.path / "logs").mkdir(exist_ok=True)
        self.dataset = Dataset(self.path / "data")

    @property
    def checkpoint_path(self) -> Path:
        return self.path / "checkpoint.pt"

    def log(self, event: dict) -> None:
        with open(self.path / "logs" / "events.jsonl", "a") as f:
            f.write(json.dumps({**event, "time": time.time()}) + "\n")

    def events(self) -> list[dict]:
        p = self.path / "logs" / "events.jsonl"
        if not p.exists():
            return []
        out = []
        for line in p.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by a kill mid-write
                continue
        return out

    # -- checkpoint -----------------------------------------------------------------------
    def new_state(self) -> dict:
        cfg = self.config
        torch.manual_seed(cfg.seed)
        cm, _ = model_by_name(cfg.model)
        trainers = {}
        for name in cfg.nets:
            loss, n_out = NETS[name]
            trainers[name] = Trainer(MLP(cm.nx, n_out or cm.nu, cfg.hidden), loss, cfg.train)
        gen = torch.Generator().manual_seed(cfg.seed)
        return {"trainers": trainers, "generator": gen, "iteration": 0, "trained_on": 0}

    def load_state(self) -> dict:
        if not self.checkpoint_path.exists():
            return self.new_state()
        ck = load(self.checkpoint_path)
        gen = torch.Generator()
        gen.set_state(ck["generator"])
        return {"trainers": {k: Trainer.from_state(v) for k, v in ck["trainers"].items()},
                "generator": gen, "iteration": int(ck["iteration"]),
                "trained_on": int(ck["trained_on"])}

    def save_state(self, st: dict) -> None:
        save({"trainers": {k: t.state() for k, t in st["trainers"].items()},
              "generator": st["generator"].get_state(), "iteration": st["iteration"],
              "trained_on": st["trained_on"]}, self.checkpoint_path)

    def nets(self) -> dict:
        """The trained nets of the checkpoint, as numpy evaluators."""
        if not self.checkpoint_path.exists():
            raise RunDirError(f"{self.path} has no checkpoint yet")
        return {k: t.net.numpy() for k, t in self.load_state()["trainers"].items()}


@dataclass
class Progress:
    """What a progress display needs; ``update`` is called after each event."""

    iteration: int = 0
    samples: int = 0
    gaps: list = field(default_factory=list)
    loss: float = float("nan")

    def postfix(self) -> dict:
        g = np.array([v for v in self.gaps if np.isfinite(v)])
        return {"it": self.iteration, "samples": self.samples,
                "gap_med": f"{np.median(g):.3f}" if g.size else "-",
                "gap<1%": f"{np.mean(g <= 0.01):.2f}" if g.size else "-",
                "loss": f"{self.loss:.3g}"}


def fit_all(run: RunDir, st: dict, samples, epochs: int | None = None, progress=None) -> dict:
    """Train every net of the run on all usable samples (one round of ``epochs``)."""
    cfg = run.config
    X, T, U, val = training_arrays(samples, mirror=cfg.mirror, val_frac=cfg.train.val_frac)
    out = {}
    for name, tr in st["trainers"].items():
        target = U if tr.loss == "mse" else T
        hist = tr.fit(X, target, val, st["generator"], epochs=epochs, progress=progress)
        out[name] = {"train": hist[-1]["train"], "val": hist[-1]["val"],
                     "curve": [[h["train"], h["val"]] for h in hist]}
    return out


def train(run: RunDir, minutes: float, pool, progress: bool = True, final_fit: bool = True,
          iterations: int | None = None) -> dict:
    """DAgger until ``minutes`` have passed or the checkpoint reaches iteration ``iterations``
    (module doc); returns a summary."""
    from tqdm import tqdm
    cfg = run.config
    deadline = time.monotonic() + 60.0 * minutes
    st = run.load_state()
    ds = run.dataset
    prog = Progress(st["iteration"])
    for s in ds.samples():
        prog.samples += 1
        prog.gaps.append(s.gap)
    bar = tqdm(desc="LVIS rollouts", unit="rollout", disable=not progress, dynamic_ncols=True)
    run.log({"event": "start", "iteration": st["iteration"], "samples": prog.samples,
             "executor": pool.describe(), "minutes": minutes})
    interrupted = False
    try:
        while time.monotonic() < deadline and (iterations is None or st["iteration"] < iterations):
            it = st["iteration"]
            prog.iteration = it
            learned = st["trainers"]["cost"].net.numpy()
            todo = [t for t in iteration_tasks(it, cfg.seed, learned, cfg.sample, cfg.dagger,
                                               cfg.model) if t.name not in ds.tasks()]
            for task, samples in pool.run(todo, deadline):
                ds.append(task.name, samples)
                g = [s.gap for s in samples]
                prog.samples += len(samples)
                prog.gaps += g
                ok = [x for x in g if np.isfinite(x)]
                run.log({"event": "rollout", "task": task.name, "iteration": it,
                         "samples": len(samples), "gap_median": float(np.median(ok)) if ok else None,
                         "within_1pct": float(np.mean(np.array(ok) <= 0.01)) if ok else None,
                         "solve_time": float(np.nansum([s.solve_time for s in samples])),
                         "expert_steps": sum(s.applied == "expert" for s in samples),
                         "check_failed": sum(s.status == "check_failed" for s in samples)})
                bar.update(1)
                bar.set_postfix(prog.postfix())
            if any(t.name not in ds.tasks() for t in iteration_tasks(
                    it, cfg.seed, learned, cfg.sample, cfg.dagger, cfg.model)):
                break  # deadline inside the iteration: its missing rollouts wait for a resume
            _train_round(run, st, bar, prog)
            st["iteration"] = it + 1
            run.save_state(st)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        pool.close()
    n = len(ds.samples())
    if final_fit and not interrupted and n > st["trained_on"]:
        _train_round(run, st, None, prog)  # the tail of an unfinished iteration
        run.save_state(st)
    run.log({"event": "stop", "iteration": st["iteration"], "samples": n,
             "interrupted": interrupted})
    if interrupted:
        raise KeyboardInterrupt
    return {"iteration": st["iteration"], "samples": n, "trained_on": st["trained_on"]}


def _train_round(run: RunDir, st: dict, bar, prog: Progress, epochs: int | None = None) -> dict:
    samples = run.dataset.samples()
    t0 = time.perf_counter()

    def show(rec):
        prog.loss = rec["train"]
        if bar is not None:
            bar.set_postfix(prog.postfix())

    losses = fit_all(run, st, samples, epochs=epochs, progress=show)
    st["trained_on"] = len(samples)
    event = {"event": "train", "iteration": st["iteration"], "samples": len(samples),
             "seconds": time.perf_counter() - t0, "losses": losses}
    run.log(event)
    return event


def fit_round(run: RunDir, epochs: int) -> dict:
    """``epochs`` more epochs of every net on the whole dataset, checkpointed (thesis 5.4.1
    trained the cart-pole for 500 epochs in all); returns the final losses."""
    st = run.load_state()
    event = _train_round(run, st, None, Progress(st["iteration"]), epochs)
    run.save_state(st)
    return {k: {"train": v["train"], "val": v["val"]} for k, v in event["losses"].items()}
