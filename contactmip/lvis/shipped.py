"""Trained LVIS runs shipped with the package, each with its provenance (thesis 5.4.1 grid).

A shipped run is a whole run directory (``config.json``, ``checkpoint.pt``, the Parquet dataset
and the logs) under ``contactmip/data/lvis/<name>/``, beside two files:

    provenance.json   the run's config, the command that trained it (and the one that
                      evaluated it), the code version it was trained with, the dataset hash and
                      the sample and training figures
    eval.json         the stored evaluation (every grid run of every controller) behind the
                      published figure

``resolve(name)`` lets every command that takes a run directory take a shipped name instead;
``check(name)`` re-hashes the dataset and re-reads the checkpoint against the provenance.
"""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from contactmip.outcome import Check, Report

from .errors import RunDirError

ROOT = Path(__file__).resolve().parents[1] / "data" / "lvis"
RUN_FILES = ("config.json", "checkpoint.pt")


def names() -> list[str]:
    """The shipped runs, by name."""
    return sorted(p.name for p in ROOT.glob("*") if (p / "provenance.json").exists())


def resolve(run) -> Path:
    """A run directory from a path or a shipped name (a path that exists wins)."""
    path = Path(run)
    if path.is_dir():
        return path
    if str(run) in names():
        return ROOT / str(run)
    raise RunDirError(f"{str(run)!r} is neither a run directory nor a shipped run "
                      f"(shipped: {', '.join(names()) or 'none'})")


def dataset_hash(data_dir) -> str:
    """SHA-256 over the shards of a dataset directory, by name then content (order-free)."""
    h = hashlib.sha256()
    for p in sorted(Path(data_dir).glob("*.parquet")):
        h.update(p.name.encode())
        h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()


def provenance(name: str) -> dict:
    return json.loads((resolve(name) / "provenance.json").read_text())


def stored_eval(name: str) -> dict:
    return json.loads((resolve(name) / "eval.json").read_text())


def check(name: str) -> Report:
    """Re-derive what the provenance states: the dataset hash and sample count, the config, and
    a checkpoint that loads with one net per configured name; one Check each."""
    from .run import RunDir
    path, prov = resolve(name), provenance(name)
    run = RunDir(path)
    digest, samples = dataset_hash(path / "data"), len(run.dataset.samples())
    nets, want = sorted(run.nets()), sorted(prov["config"]["nets"])
    checks = (Check("dataset_hash", digest == prov["dataset_hash"],
                    detail=f"{digest[:12]} against {prov['dataset_hash'][:12]}"),
              Check("samples", samples == prov["samples"],
                    detail=f"{samples} against {prov['samples']}"),
              Check("config", json.loads(json.dumps(run.config.to_dict())) == prov["config"]),
              Check("nets", nets == want, detail=f"{nets} against {want}"))
    return Report(checks, subject=f"shipped run {name!r}")


def package(run_dir, name: str, eval_dir, train_command: str, eval_command: str,
            code_version: str, notes: dict | None = None) -> Path:
    """Copy a finished run and its evaluation into the package data as ``name`` (used once per
    shipped model; the provenance records how to make it again)."""
    from .evaluate import dataset_stats
    from .run import RunDir
    run = RunDir(run_dir)
    report = json.loads((Path(eval_dir) / "eval.json").read_text())
    dest = ROOT / name
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "logs").mkdir(parents=True)
    for f in RUN_FILES:
        shutil.copy2(run.path / f, dest / f)
    shutil.copy2(run.path / "logs" / "events.jsonl", dest / "logs" / "events.jsonl")
    shutil.copytree(run.path / "data", dest / "data")
    samples = run.dataset.samples()
    summary = report["summary"]
    per_env = "environments" in summary  # an evaluation across an environment parameter (5.5)
    keys = ("grid", "seconds", "parameter", "environments", "fig5_14") if per_env else \
        ("grid", "seconds", "controllers")
    prov = {"name": name, "config": run.config.to_dict(), "train_command": train_command,
            "eval_command": eval_command, "code_version": code_version,
            "dataset_hash": dataset_hash(dest / "data"), "samples": len(samples),
            "dataset": dataset_stats(samples, run.events()),
            "training": summary.get("training"),
            "notes": notes or {},
            "evaluation": {k: summary[k] for k in keys if k in summary}}
    runs = "runs_env" if per_env else "runs"
    (dest / "provenance.json").write_text(json.dumps(prov, indent=1))
    (dest / "eval.json").write_text(json.dumps({"summary": summary, runs: report[runs]},
                                               indent=1))
    return dest
