"""The run directory: a collection killed mid-iteration resumes with nothing lost or duplicated;
Ray and the local process pool give the same samples for the same tasks."""
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from contactmip.lvis.collect import LocalPool, RayPool, SampleTask
from contactmip.lvis.run import RunDir, train
from contactmip.lvis.sample import SampleConfig

CONFIG = """
from contactmip.lvis.dagger import DaggerConfig
from contactmip.lvis.nets import TrainConfig
from contactmip.lvis.run import RunConfig
from contactmip.lvis.sample import SampleConfig
cfg = RunConfig(seed=7, sample=SampleConfig(time_limit=0.3), dagger=DaggerConfig(rollouts=3, steps=3),
                train=TrainConfig(epochs=1, batch_size=8))
"""


def config():
    ns = {}
    exec(CONFIG, ns)
    return ns["cfg"]


def test_resume_after_a_killed_collection_loses_and_duplicates_nothing(tmp_path):
    path = tmp_path / "run"
    code = CONFIG + f"""
from contactmip.lvis.collect import LocalPool
from contactmip.lvis.run import RunDir, train
train(RunDir({str(path)!r}, cfg), 10.0, LocalPool(1), progress=False)
"""
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    data = path / "data"
    try:
        t0 = time.monotonic()
        while not list(data.glob("*.parquet")) and time.monotonic() - t0 < 90:
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    before = {p.name: p.read_bytes() for p in data.glob("*.parquet")}
    assert 1 <= len(before) < 3, "the kill should land inside iteration 0"
    run = RunDir(path, config())
    summary = train(run, 10.0, LocalPool(1), progress=False, iterations=1)
    for name, raw in before.items():  # committed shards untouched
        assert (data / name).read_bytes() == raw
    assert run.dataset.tasks() == {"it0000-r00", "it0000-r01", "it0000-r02"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        samples = run.dataset.samples()
    keys = [s.key for s in samples]
    assert len(keys) == len(set(keys))
    for task in run.dataset.tasks():  # each rollout's steps are 0..k without gaps
        steps = sorted(s.step for s in samples if s.key.startswith(task))
        assert steps == list(range(len(steps)))
    assert summary == {"iteration": 1, "samples": len(samples), "trained_on": len(samples)}
    assert run.load_state()["iteration"] == 1


def test_ray_cluster_gives_the_same_samples_as_the_local_pool():
    pytest.importorskip("ray")
    rng = np.random.default_rng(11)
    states = [tuple(np.r_[0.0, 0.05 * rng.standard_normal(), 0.5 * rng.standard_normal(2)])
              for _ in range(4)]
    # a node limit, not a time limit, so each sample is a function of its state only
    cfg = SampleConfig(time_limit=None, gap=1e-3, params=(("limits/nodes", 30),))
    tasks = [SampleTask(f"t{i}", tuple(states[2 * i:2 * i + 2]), cfg) for i in range(2)]
    local = LocalPool(2)
    try:
        a = {t.name: r for t, r in local.run(tasks)}
    finally:
        local.close()
    ray_pool = RayPool("local", num_cpus=2)
    try:
        assert "2 CPUs" in ray_pool.describe()
        b = {t.name: r for t, r in ray_pool.run(tasks)}
    finally:
        ray_pool.close()
    assert a.keys() == b.keys() == {"t0", "t1"}
    for name in a:
        for s, r in zip(a[name], b[name]):
            assert s.key == r.key and s.x0 == r.x0
            assert (s.status, s.nodes) == (r.status, r.nodes)
            assert np.isclose(s.J_ub, r.J_ub, rtol=1e-9) and np.isclose(s.J_lb, r.J_lb, rtol=1e-9)
            assert np.allclose(s.u, r.u, rtol=1e-7, atol=1e-7)
            assert s.J_lb <= s.J_ub + 1e-9
