"""A training run in a directory: config, dataset, checkpoints and logs; stop and resume freely.

Layout of ``RUN/``::

    config.json          the RunConfig (a resumed run must ask for the same one)
    data/                the Dataset: one Parquet shard per DAgger rollout (partial when the
                         time budget cut it)
    checkpoint.pt        nets, Adam states, torch RNG state, next iteration, trained sample count
    logs/events.jsonl    one JSON line per committed rollout and per training round

:func:`train` loops over DAgger iterations (thesis 5.3.5): collect the iteration's rollouts in
parallel (each shard is committed when its rollout finishes), then train the cost-to-go net on
everything so far with the interval loss (eq. 5.10) and the policy net with MSE (5.3.6), then
checkpoint. Iteration ``i``'s rollouts use the nets of checkpoint ``i`` and their initial
states and seeds depend only on ``(seed, i, rollout)``, so after a crash or Ctrl-C the rollouts
whose shards are complete are skipped, the others are redone, and nothing is lost or
duplicated. The time budget is honoured inside a rollout: at the deadline each running rollout
stops before its next step (so at most one sample's time limit late) and commits its samples
as a partial shard, which the next run of the same directory continues from where it stopped.
"""
from __future__ import annotations

import json
import pickle
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from contactmip.contact import params
from contactmip.contact.spec import learning_setup
from contactmip.errors import InputError

from .collect import model_by_name
from .dagger import DaggerConfig, Resume, iteration_tasks
from .dataset import Dataset, training_arrays, usable
from .errors import DatasetError, RunDirError
from .nets import MLP, TrainConfig, Trainer, load, model_input_scaling, save
from .sample import SampleConfig, is_int, is_number

NETS = {"cost": ("interval", 1), "policy": ("mse", None), "upper": ("upper", 1),
        "lower": ("lower", 1)}


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run (defaults: the original's cart-pole setup)."""

    model: str = "cartpole"  # a shipped model name or a model file (contact.load_model)
    seed: int = 0
    sample: SampleConfig = SampleConfig()
    dagger: DaggerConfig = DaggerConfig()
    train: TrainConfig = TrainConfig()
    hidden: tuple[int, ...] | None = None  # None: the model file's [training] hidden, else the
    # cart-pole's 4-24-24-1 (5-24-24-1 with the wall distance varied)
    mirror: bool | None = None  # (x, u) -> (-x, -u) augmentation (5.4.1); None: the model's
    nets: tuple[str, ...] = ("cost", "policy")  # add "upper", "lower" for the baselines
    vary: tuple[str, ...] = ()  # environment parameters drawn per rollout, net inputs (5.5)

    def __post_init__(self):
        cm, _ = model_by_name(self.model)  # a bad name or model file fails here, with its field
        object.__setattr__(self, "vary", tuple(self.vary))
        if len(set(self.vary)) != len(self.vary):
            raise InputError(f"vary names each environment parameter once, not {self.vary!r}")
        for name in self.vary:
            params.parameter(cm, name)  # ParameterError naming the model's parameters
        if self.mirror is None:
            object.__setattr__(self, "mirror", cm.mirror)
        elif self.mirror and not cm.mirror:
            raise InputError(f"mirror augmentation needs a model symmetric under (x, u) -> "
                             f"(-x, -u); {cm.name}'s model file does not declare mirror = true")
        if self.hidden is None:
            layers = learning_setup(self.model)[1].get("hidden", (24, 24))
            object.__setattr__(self, "hidden", layers)
        if not (is_int(self.seed) and self.seed >= 0):
            raise InputError(f"seed must be an integer >= 0, not {self.seed!r}")
        t = self.train
        if not (is_int(t.epochs) and t.epochs >= 1 and is_int(t.batch_size) and t.batch_size >= 1):
            raise InputError(f"training epochs and batch size must be integers >= 1, not "
                             f"{t.epochs!r} and {t.batch_size!r}")
        if not (is_number(t.lr) and t.lr > 0 and is_number(t.weight_decay) and t.weight_decay >= 0
                and is_number(t.val_frac) and 0 <= t.val_frac < 1):
            raise InputError("training needs lr > 0, weight_decay >= 0 and val_frac in [0, 1)")
        if not self.hidden or not all(is_int(h) and h >= 1 for h in self.hidden):
            raise InputError(f"hidden layer sizes must be integers >= 1, not {self.hidden!r}")
        if not {"cost", "policy"} <= set(self.nets) or len(set(self.nets)) != len(self.nets) \
                or not set(self.nets) <= set(NETS):
            raise InputError(f"nets must hold 'cost', 'policy' (DAgger and the evaluation use "
                             f"both) and names from {sorted(NETS)}, once each, not {self.nets!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["sample"] = self.sample.to_dict()
        d["dagger"] = self.dagger.to_dict()
        d["train"] = self.train.to_dict()
        if not self.vary:  # written only when used: runs made before it stay equal
            del d["vary"]
        else:
            d["vary"] = list(self.vary)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RunConfig":
        return cls(model=d["model"], seed=d["seed"], sample=SampleConfig.from_dict(d["sample"]),
                   dagger=DaggerConfig(**{**d["dagger"], "v_sigmas": tuple(d["dagger"]["v_sigmas"])}),
                   train=TrainConfig(**d["train"]), hidden=tuple(d["hidden"]),
                   mirror=d["mirror"], nets=tuple(d["nets"]), vary=tuple(d.get("vary", ())))

    def env_defaults(self) -> dict[str, float]:
        """``{parameter: nominal value}`` of the varied parameters, in net input order."""
        cm, _ = model_by_name(self.model)
        return {n: params.parameter(cm, n).nominal for n in self.vary}


class RunDir:
    """The files of one run (module doc)."""

    def __init__(self, path, config: RunConfig | None = None):
        """Open the run at ``path``; with ``config``, make it if it does not exist (a folder
        that exists must be empty or a run of the same configuration). Opening without a config
        writes nothing, so a finished run can be read from a read-only place."""
        self.path = Path(path)
        cfg_file = self.path / "config.json"
        if self.path.exists() and not self.path.is_dir():
            raise RunDirError(f"{self.path} is a file, not a run directory")
        if cfg_file.is_file():
            stored = _stored_config(cfg_file)
            if config is not None and config != stored:
                raise RunDirError(f"{self.path} was made with a different configuration; "
                                  f"use a new directory or the same options")
            self.config = stored
        elif config is None:
            raise RunDirError(f"{self.path} is not a run directory (no config.json)")
        elif self.path.is_dir() and any(self.path.iterdir()):
            raise RunDirError(f"{self.path} is not empty and not a run directory (no "
                              f"config.json); give a new or empty folder, or a run to resume")
        else:
            try:
                self.path.mkdir(parents=True, exist_ok=True)
                tmp = cfg_file.with_suffix(".json.tmp")
                tmp.write_text(json.dumps(config.to_dict(), indent=1))
                tmp.replace(cfg_file)
            except OSError as err:
                raise RunDirError(f"cannot make the run directory {self.path}: "
                                  f"{err.strerror or err}") from None
            self.config = config
        self.dataset = Dataset(self.path / "data")

    @property
    def checkpoint_path(self) -> Path:
        return self.path / "checkpoint.pt"

    def log(self, event: dict) -> None:
        (self.path / "logs").mkdir(exist_ok=True)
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
        cm, L = model_by_name(cfg.model)
        ranges = [params.parameter(cm, n) for n in cfg.vary]
        trainers = {}
        for name in cfg.nets:
            loss, n_out = NETS[name]
            n_in = cm.nx + len(cfg.vary)
            net = MLP(n_in, n_out or cm.nu, cfg.hidden)
            if cfg.train.scales == "model":
                net.set_inputs(*model_input_scaling(cm, [(p.low, p.high) for p in ranges]))
            if cfg.train.prior == "lqr" and n_out == 1:  # the cost nets, not the policy
                S = np.zeros((n_in, n_in))
                S[: cm.nx, : cm.nx] = L.S
                net.set_prior(np.concatenate([cm.x_star, [p.nominal for p in ranges]]), S)
            trainers[name] = Trainer(net, loss, cfg.train)
        gen = torch.Generator().manual_seed(cfg.seed)
        return {"trainers": trainers, "generator": gen, "iteration": 0, "trained_on": 0}

    def load_state(self) -> dict:
        if not self.checkpoint_path.exists():
            return self.new_state()
        try:
            ck = load(self.checkpoint_path)
        except (RuntimeError, OSError, EOFError, ValueError, KeyError,
                pickle.UnpicklingError) as err:  # what torch.load raises for a damaged file
            raise RunDirError(f"{self.checkpoint_path} cannot be read ({type(err).__name__}: "
                              f"{err}); restore it or start a new run") from None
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


def _stored_config(cfg_file: Path) -> RunConfig:
    try:
        return RunConfig.from_dict(json.loads(cfg_file.read_text()))
    except (OSError, ValueError, KeyError, TypeError) as err:  # JSONDecodeError is a ValueError
        raise RunDirError(f"{cfg_file} is not a run configuration ({type(err).__name__}: "
                          f"{err})") from None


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
    X, T, U, val = training_arrays(samples, mirror=cfg.mirror, val_frac=cfg.train.val_frac,
                                   env=cfg.env_defaults())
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
    (module doc); returns a summary, with the rollouts left partial for a resume."""
    from tqdm import tqdm
    if not (is_number(minutes) and minutes > 0):
        raise InputError(f"the time budget must be a number of minutes > 0, not {minutes!r}")
    if iterations is not None and not (is_int(iterations) and iterations >= 1):
        raise InputError(f"iterations must be None or an integer >= 1, not {iterations!r}")
    cfg = run.config
    deadline = time.time() + 60.0 * minutes  # wall clock: workers read it in other processes
    grace = 2.0 * (cfg.sample.time_limit or 60.0) + 30.0  # a generous bound on one step
    st = run.load_state()
    ds = run.dataset
    prog = Progress(st["iteration"])
    for s in ds.samples():
        prog.samples += 1
        prog.gaps.append(s.gap)
    bar = tqdm(desc="LVIS rollouts", unit="rollout", disable=not progress, dynamic_ncols=True)
    run.log({"event": "start", "iteration": st["iteration"], "samples": prog.samples,
             "executor": pool.describe(), "minutes": minutes, "torn": ds.skipped})
    interrupted = False
    try:
        while time.time() < deadline and (iterations is None or st["iteration"] < iterations):
            it = st["iteration"]
            prog.iteration = it
            learned = st["trainers"]["cost"].net.numpy()
            done, partial = ds.tasks(), ds.partial()
            todo = [t if t.name not in partial else
                    replace(t, resume=Resume.from_dict(partial[t.name]))
                    for t in iteration_tasks(it, cfg.seed, learned, cfg.sample, cfg.dagger,
                                             cfg.model, cfg.vary) if t.name not in done]
            for task, seg in pool.run(todo, deadline, grace):
                samples = seg.samples
                if not samples and seg.resume is not None:
                    continue  # started after the deadline: nothing to commit
                ds.append(task.name, samples,
                          None if seg.resume is None else seg.resume.to_dict())
                g = [s.gap for s in samples]
                prog.samples += len(samples)
                prog.gaps += g
                ok = [x for x in g if np.isfinite(x)]
                run.log({"event": "rollout", "task": task.name, "iteration": it,
                         "first_step": task.resume.step if task.resume else 0,
                         "partial": seg.resume is not None,
                         "samples": len(samples), "gap_median": float(np.median(ok)) if ok else None,
                         "within_1pct": float(np.mean(np.array(ok) <= 0.01)) if ok else None,
                         "solve_time": float(np.nansum([s.solve_time for s in samples])),
                         "expert_steps": sum(s.applied == "expert" for s in samples),
                         "check_failed": sum(s.status == "check_failed" for s in samples)})
                bar.update(1)
                bar.set_postfix(prog.postfix())
            if any(t.name not in ds.tasks() for t in iteration_tasks(
                    it, cfg.seed, learned, cfg.sample, cfg.dagger, cfg.model, cfg.vary)):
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
    partial = sorted(ds.partial())
    run.log({"event": "stop", "iteration": st["iteration"], "samples": n,
             "interrupted": interrupted, "partial": partial})
    if interrupted:
        raise KeyboardInterrupt
    return {"iteration": st["iteration"], "samples": n, "trained_on": st["trained_on"],
            "partial": partial}


def _train_round(run: RunDir, st: dict, bar, prog: Progress, epochs: int | None = None):
    """One round of :func:`fit_all` on the whole dataset, logged; skipped (None) while no sample
    is usable (every solve so far ended without an incumbent), so collection goes on."""
    samples = run.dataset.samples()
    if not usable(samples):
        run.log({"event": "train_skipped", "iteration": st["iteration"],
                 "samples": len(samples), "reason": "no usable samples"})
        return None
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
    if not (is_int(epochs) and epochs >= 1):
        raise InputError(f"epochs must be an integer >= 1, not {epochs!r}")
    st = run.load_state()
    if not usable(run.dataset.samples()):
        raise DatasetError(f"{run.path} has no usable samples (finite J_lb, J_ub and u) to fit")
    event = _train_round(run, st, None, Progress(st["iteration"]), epochs)
    run.save_state(st)
    return {k: {"train": v["train"], "val": v["val"]} for k, v in event["losses"].items()}
