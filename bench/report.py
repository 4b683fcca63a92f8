"""Shared output of the benchmarks: an aligned text table and a JSON file in bench/results/."""
from __future__ import annotations

import json
import math
import platform
import secrets
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


TUNED, HELDOUT = "tuned", "held-out"


def add_heldout_arg(parser) -> None:
    """``--heldout-seed S``: reproduce a run's held-out instances (default: a fresh seed)."""
    parser.add_argument("--heldout-seed", type=int, default=None, metavar="S",
                        help="seed of the held-out instances (default: a fresh one from "
                             "`secrets`, printed and written to the JSON)")


def heldout_seed(given: int | None) -> int:
    """The held-out part's seed: ``given``, or a fresh 32-bit one; printed either way."""
    seed = secrets.randbits(32) if given is None else int(given)
    print(f"held-out seed {seed} (instances never used for tuning; reproduce with "
          f"--heldout-seed {seed})", flush=True)
    return seed


def heldout_rng(seed: int, *stream: int) -> np.random.Generator:
    """The held-out generator of one stream (a benchmark's class, size, world...): seeded by
    the entropy list [seed, 20, *stream] (20: a tag, so that no held-out stream is a tuned
    instance's ``default_rng(k)``, whose entropy is the one word [k])."""
    return np.random.default_rng([seed, 20, *stream])


def fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if math.isnan(v):
            return "-"
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def print_table(rows: list[dict], columns: list[str], title: str = "") -> None:
    cells = [[fmt(r.get(c)) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    if title:
        print(f"\n{title}")
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths)))
    print("  ".join("-" * w for w in widths))
    for row in cells:
        print("  ".join(v.ljust(w) for v, w in zip(row, widths)))


def speed_probe(n: int = 2_000_000) -> float:
    """Seconds of a fixed pure-Python loop: the machine's speed at that moment (this one's
    moves by 1.5-2x within minutes), printed beside timings that are compared with published
    ones from other hardware."""
    t0 = time.perf_counter()
    s = 0
    for i in range(n):
        s += i
    return time.perf_counter() - t0


def machine() -> dict:
    import os
    return {"python": platform.python_version(), "cpus": os.cpu_count(),
            "load_avg_1m": os.getloadavg()[0], "date": time.strftime("%Y-%m-%d %H:%M")}


def write_json(name: str, data: dict) -> Path:
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({"machine": machine(), **data}, indent=1, default=_jsonable))
    tmp.replace(path)
    return path


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(type(v))


def median(values) -> float:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else float("nan")
