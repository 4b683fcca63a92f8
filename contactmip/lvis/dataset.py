"""An append-only dataset of interval samples: Parquet shards (pyarrow) plus a small manifest.

Each shard holds the samples of one finished task (a DAgger rollout, a batch of independent
samples) and is named after it (``<task>.parquet``). It is written to a temporary name in the
same directory and renamed, so a shard is either absent or whole. ``manifest.json`` (also
written by rename) lists the shards with their row counts; a shard whose rename happened but
whose manifest update did not (a crash in between) is still read, since the file is complete.
Reading skips, with a warning, a shard that does not parse (a torn file copied in from
elsewhere, a truncated disk) and any sample whose key was already read.

Mirror augmentation for the symmetric cart-pole, ``(x, u) -> (-x, -u)`` with the same interval
(thesis 5.4.1), is applied when arrays are drawn for training (:func:`training_arrays`).
"""
from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .errors import DatasetError
from .sample import Sample

MANIFEST = "manifest.json"


class TornShardWarning(UserWarning):
    """A shard could not be read and was skipped."""


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class Dataset:
    """``Dataset(root)``: ``append(task, samples)``, ``tasks()``, ``samples()``."""

    def __init__(self, root):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.skipped: list[str] = []

    # -- writing --------------------------------------------------------------------------
    def append(self, task: str, samples: list[Sample]) -> Path:
        """Write one task's samples as a new shard; a task is written at most once."""
        if not task or "/" in task or task.startswith("."):
            raise DatasetError(f"bad task name {task!r}")
        path = self.root / f"{task}.parquet"
        if path.exists():
            raise DatasetError(f"shard {path.name} exists: task {task!r} was already written")
        keys = [s.key for s in samples]
        if len(set(keys)) != len(keys):
            raise DatasetError(f"task {task!r} has duplicated sample keys")
        table = pa.Table.from_pylist([s.row() for s in samples]) if samples else \
            pa.table({"key": pa.array([], pa.string())})
        tmp = self.root / f".{task}.{os.getpid()}.parquet.tmp"
        pq.write_table(table, tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
        man = self.manifest()
        man["shards"][path.name] = {"rows": len(samples)}
        _atomic_write_text(self.root / MANIFEST, json.dumps(man, indent=1, sort_keys=True))
        return path

    # -- reading --------------------------------------------------------------------------
    def manifest(self) -> dict:
        p = self.root / MANIFEST
        if not p.exists():
            return {"format": 1, "shards": {}}
        try:
            man = json.loads(p.read_text())
        except json.JSONDecodeError as err:
            raise DatasetError(f"{p}: manifest does not parse: {err}") from err
        if "shards" not in man:
            raise DatasetError(f"{p}: manifest has no 'shards'")
        return man

    def shard_paths(self) -> list[Path]:
        return sorted(self.root.glob("*.parquet"))

    def tasks(self) -> set[str]:
        """Tasks whose shard is present (whole, by the rename)."""
        return {p.stem for p in self.shard_paths()}

    def samples(self) -> list[Sample]:
        """Every sample of every readable shard, first occurrence of each key only; skipped
        shards are listed in ``self.skipped`` and reported by a :class:`TornShardWarning`."""
        out, seen, self.skipped = [], set(), []
        for p in self.shard_paths():
            try:
                rows = pq.read_table(p).to_pylist()
            except (pa.ArrowInvalid, OSError) as err:
                self.skipped.append(p.name)
                warnings.warn(f"skipping torn shard {p.name}: {err}", TornShardWarning,
                              stacklevel=2)
                continue
            for r in rows:
                if r["key"] in seen:
                    warnings.warn(f"{p.name}: duplicate sample {r['key']} ignored", stacklevel=2)
                    continue
                seen.add(r["key"])
                out.append(Sample.from_row(r))
        return out

    def __len__(self) -> int:
        return len(self.samples())


def training_arrays(samples: list[Sample], mirror: bool = False, val_frac: float = 0.2):
    """``X (n, nx)``, cost targets ``[J_lb, J_ub]``, inputs ``U`` and the validation mask of the
    usable samples; with ``mirror`` each sample also appears as ``(-x0, -u)`` (same interval).

    The split (``val_frac`` to validation) is by sample key (a stable hash), so a sample stays on its side across
    DAgger iterations and its mirror image on the same side.
    """
    use = [s for s in samples if s.usable and np.isfinite(s.u).all()]
    if not use:
        raise DatasetError("no usable samples (finite J_lb, J_ub and u)")
    X = np.array([s.x0 for s in use], float)
    T = np.array([[s.J_lb, s.J_ub] for s in use], float)
    U = np.array([s.u for s in use], float)
    val = np.array([_bucket(s.key) < val_frac for s in use])
    if mirror:
        X, T, U, val = (np.vstack([X, -X]), np.vstack([T, T]), np.vstack([U, -U]),
                        np.concatenate([val, val]))
    return X, T, U, val


def _bucket(key: str) -> float:
    """A stable value in [0, 1) from a sample key (BLAKE2b), independent of Python's hash seed."""
    return int.from_bytes(hashlib.blake2b(key.encode(), digest_size=8).digest(), "big") / 2.0**64
