"""Shared by the LVIS resume tests: start a training run in a child process and kill it as soon
as its first shard is committed."""
import subprocess
import sys
import time
from pathlib import Path


def kill_after_first_shard(path: Path, config_code: str, cap: float = 600.0) -> dict[str, bytes]:
    """Run ``train`` on ``cfg`` (defined by ``config_code``) into ``path`` in a child process,
    kill it once a shard exists (or after ``cap`` seconds: a cap for a hung child, not a speed
    test) and return the committed shards' bytes by name."""
    code = config_code + f"""
from contactmip.lvis.collect import LocalPool
from contactmip.lvis.run import RunDir, train
train(RunDir({str(path)!r}, cfg), 10.0, LocalPool(1), progress=False)
"""
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    data = path / "data"
    try:
        t0 = time.monotonic()
        while (not list(data.glob("*.parquet")) and proc.poll() is None
               and time.monotonic() - t0 < cap):
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    return {p.name: p.read_bytes() for p in data.glob("*.parquet")}
