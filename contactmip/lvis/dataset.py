"""An append-only dataset of interval samples: Parquet shards (pyarrow) plus a small manifest.

Each shard holds the samples of one task (a DAgger rollout, a batch of independent samples) and
is named after it (``<task>.parquet``). It is written to a temporary name in the same directory,
flushed to disk and renamed, so a shard is either absent or whole, and a crash mid-write leaves
the previous version. A task cut short (a rollout stopped by the time budget) is a *partial*
shard: its Parquet metadata holds what is needed to continue it (``resume``); the continuation's
samples are appended by writing the whole task again under the same name, so the shard is
replaced at once and no sample is lost or written twice. Shards written before partial shards
existed carry no metadata and are whole tasks.

Reading skips, with a :class:`TornShardWarning`, a shard that does not parse (a truncated file, a
torn copy) and any sample whose key was already read. A torn shard does not count as done: its
task is neither in :meth:`Dataset.tasks` nor in :meth:`Dataset.partial`, so a resume runs it
again, and :meth:`Dataset.append` moves the torn file aside (``<task>.parquet.torn``) before it
writes the new one. ``manifest.json`` (also written by rename) lists the shards with their row
counts, for people; the shards themselves are what is read (a manifest that does not parse is
written afresh by the next ``append``).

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
from .sample import Sample, env_value

MANIFEST = "manifest.json"
META_KEY = b"contactmip"  # Parquet key-value metadata: {"complete": bool, "resume": ...}


class TornShardWarning(UserWarning):
    """A shard could not be read and was skipped."""


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Dataset:
    """``Dataset(root)``: ``append(task, samples, resume)``, ``tasks()``, ``partial()``,
    ``samples()``. The folder is made by the first ``append``."""

    def __init__(self, root):
        self.root = Path(root)
        self.skipped: list[str] = []
        self._cache: dict[str, tuple] = {}  # shard name -> ((size, mtime), rows, meta) or None

    # -- writing --------------------------------------------------------------------------
    def append(self, task: str, samples: list[Sample], resume: dict | None = None) -> Path:
        """Write a task's samples; ``resume`` (JSON-able) marks the task partial and says how
        to continue it. A partial task's shard is extended by later calls (same ``task``); a
        complete one is written at most once."""
        if not task or "/" in task or task.startswith("."):
            raise DatasetError(f"bad task name {task!r}")
        self.root.mkdir(parents=True, exist_ok=True)
        path = self.root / f"{task}.parquet"
        old: list[Sample] = []
        if path.exists():
            shard = self._shard(path)
            if shard is None:  # torn: its task is redone from the start
                path.replace(_free_name(path.with_name(path.name + ".torn")))
            elif shard[1].get("complete", True):
                raise DatasetError(f"shard {path.name} exists: task {task!r} was already written")
            else:
                old = [Sample.from_row(r) for r in shard[0]]
        rows = old + list(samples)
        keys = [s.key for s in rows]
        if len(set(keys)) != len(keys):
            raise DatasetError(f"task {task!r} has duplicated sample keys")
        table = pa.Table.from_pylist([s.row() for s in rows]) if rows else \
            pa.table({"key": pa.array([], pa.string())})
        meta = {"complete": resume is None, "resume": resume}
        table = table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
        tmp = self.root / f".{task}.{os.getpid()}.parquet.tmp"
        pq.write_table(table, tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
        _fsync_dir(self.root)
        try:
            man = self.manifest()
        except DatasetError:  # a manifest edited by hand: list the shards afresh
            man = {"format": 1, "shards": {p.name: {"rows": len(s[0])} for p in self.shard_paths()
                                           if (s := self._shard(p)) is not None}}
        man["shards"][path.name] = {"rows": len(rows), **({} if resume is None else
                                                           {"partial": True})}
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

    def _shard(self, path: Path):
        """``(rows, meta)`` of a readable shard, None for a torn one or one whose rows are not
        samples (cached per file version)."""
        st = path.stat()
        stamp = (st.st_size, st.st_mtime_ns)
        hit = self._cache.get(path.name)
        if hit is not None and hit[0] == stamp:
            return hit[1]
        try:
            table = pq.read_table(path)
            raw = (table.schema.metadata or {}).get(META_KEY)
            meta = json.loads(raw) if raw else {"complete": True, "resume": None}
            rows = table.to_pylist()
            for r in rows:
                Sample.from_row(r)
            shard = (rows, meta)
        except (pa.ArrowInvalid, OSError, json.JSONDecodeError, UnicodeDecodeError, TypeError,
                KeyError):
            shard = None
        self._cache[path.name] = (stamp, shard)
        return shard

    def tasks(self) -> set[str]:
        """Tasks whose shard is readable and complete (a torn or partial one is not done)."""
        return {p.stem for p in self.shard_paths()
                if (s := self._shard(p)) is not None and s[1].get("complete", True)}

    def partial(self) -> dict[str, dict]:
        """``{task: resume}`` of the readable partial shards."""
        return {p.stem: s[1]["resume"] for p in self.shard_paths()
                if (s := self._shard(p)) is not None and not s[1].get("complete", True)}

    def samples(self) -> list[Sample]:
        """Every sample of every readable shard (partial ones included), first occurrence of
        each key only; skipped shards are listed in ``self.skipped`` and reported by a
        :class:`TornShardWarning`."""
        out, seen, self.skipped = [], set(), []
        for p in self.shard_paths():
            shard = self._shard(p)
            if shard is None:
                self.skipped.append(p.name)
                warnings.warn(f"skipping torn shard {p.name} (its task will be redone)",
                              TornShardWarning, stacklevel=2)
                continue
            for r in shard[0]:
                if r["key"] in seen:
                    warnings.warn(f"{p.name}: duplicate sample {r['key']} ignored", stacklevel=2)
                    continue
                seen.add(r["key"])
                out.append(Sample.from_row(r))
        return out

    def __len__(self) -> int:
        return len(self.samples())


def _free_name(path: Path) -> Path:
    """``path``, or ``path.1``, ``path.2``, ... : the first that does not exist."""
    out, k = path, 0
    while out.exists():
        k += 1
        out = path.with_name(f"{path.name}.{k}")
    return out


def usable(samples: list[Sample]) -> list[Sample]:
    """The samples a net can learn from: a finite interval and a finite input."""
    return [s for s in samples if s.usable and np.isfinite(s.u).all()]


def training_arrays(samples: list[Sample], mirror: bool = False, val_frac: float = 0.2,
                    env: dict[str, float] | None = None):
    """``X (n, nx)``, cost targets ``[J_lb, J_ub]``, inputs ``U`` and the validation mask of the
    usable samples; with ``mirror`` each sample also appears as ``(-x0, -u)`` (same interval).
    ``env`` (``{parameter: default}``) appends each sample's parameter values to its row of
    ``X`` (thesis 5.5; the default for a sample without them); mirroring leaves them as they are
    (the cart-pole's walls are symmetric).

    The split (``val_frac`` to validation) is by sample key (a stable hash), so a sample stays on its side across
    DAgger iterations and its mirror image on the same side.
    """
    use = usable(samples)
    if not use:
        raise DatasetError("no usable samples (finite J_lb, J_ub and u)")
    X = np.array([s.x0 for s in use], float)
    T = np.array([[s.J_lb, s.J_ub] for s in use], float)
    U = np.array([s.u for s in use], float)
    val = np.array([_bucket(s.key) < val_frac for s in use])
    E = np.array([[env_value(s, k, d) for k, d in (env or {}).items()] for s in use],
                 float).reshape(len(use), -1)
    if mirror:
        X, T, U, val, E = (np.vstack([X, -X]), np.vstack([T, T]), np.vstack([U, -U]),
                           np.concatenate([val, val]), np.vstack([E, E]))
    return np.hstack([X, E]), T, U, val


def _bucket(key: str) -> float:
    """A stable value in [0, 1) from a sample key (BLAKE2b), independent of Python's hash seed."""
    return int.from_bytes(hashlib.blake2b(key.encode(), digest_size=8).digest(), "big") / 2.0**64
