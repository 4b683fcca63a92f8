"""The run directory: a collection killed mid-iteration resumes with nothing lost or duplicated;
Ray and the local process pool give the same samples for the same tasks."""
import warnings
from dataclasses import replace

import numpy as np
import pytest

from contactmip.lvis.collect import LocalPool, RayPool, SampleTask
from contactmip.lvis.run import RunDir, train
from contactmip.lvis.sample import SampleConfig
from run_kill import kill_after_first_shard

CONFIG = """
from contactmip.lvis.dagger import DaggerConfig
from contactmip.lvis.nets import TrainConfig
from contactmip.lvis.run import RunConfig
from contactmip.lvis.sample import SampleConfig
# 0.3 s could end every solve without an incumbent on a loaded machine, leaving nothing to train
# on: 2 s or 20 nodes, whichever comes first
cfg = RunConfig(seed=7, sample=SampleConfig(time_limit=2.0, params=(("limits/nodes", 20),)),
                dagger=DaggerConfig(rollouts=3, steps=3), train=TrainConfig(epochs=1, batch_size=8))
"""


def config():
    ns = {}
    exec(CONFIG, ns)
    return ns["cfg"]


def test_resume_after_a_killed_collection_loses_and_duplicates_nothing(tmp_path):
    path = tmp_path / "run"
    before = kill_after_first_shard(path, CONFIG, cap=600)
    data = path / "data"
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
    assert summary == {"iteration": 1, "samples": len(samples), "trained_on": len(samples),
                       "partial": []}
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


def test_a_rollout_cut_by_the_deadline_continues_where_it_stopped(monkeypatch):
    """Cut after two steps and continued from its Resume, a rollout gives the samples of the
    uncut rollout, no more and no fewer (node limits make each sample a function of its state)."""
    import json
    import types
    from dataclasses import replace

    import contactmip.lvis.dagger as dagger
    from contactmip.lvis.nets import MLP
    cfg = SampleConfig(time_limit=None, gap=1e-3, params=(("limits/nodes", 30),))
    task = dagger.iteration_tasks(0, 3, MLP(4, 1).numpy(), cfg,
                                  dagger.DaggerConfig(rollouts=1, steps=4, q_sigma=0.05,
                                                        v_sigmas=(0.05,)))[0]
    full = task.run()
    assert full.resume is None and len(full.samples) == 4
    clock = iter([0.0, 0.0, 10.0])  # the deadline (5) passes between steps 1 and 2
    monkeypatch.setattr(dagger, "time", types.SimpleNamespace(time=lambda: next(clock)))
    cut = task.run(deadline=5.0)
    monkeypatch.undo()
    assert [s.key for s in cut.samples] == [s.key for s in full.samples[:2]]
    assert cut.resume.step == 2
    rest = replace(task, resume=dagger.Resume.from_dict(json.loads(json.dumps(
        cut.resume.to_dict())))).run()
    assert rest.resume is None
    for a, b in zip(cut.samples + rest.samples, full.samples, strict=True):
        assert (a.key, a.step, a.applied, a.x0) == (b.key, b.step, b.applied, b.x0)
        assert np.isclose(a.J_ub, b.J_ub, rtol=1e-9) and np.allclose(a.u, b.u, atol=1e-9)


class ScriptedPool:
    """Runs no solver: each task gets the segment ``make(task)``; the tasks it saw are kept."""

    def __init__(self, make):
        self.make, self.seen = make, []

    def run(self, tasks, deadline=None, grace=0.0):
        for t in tasks:
            self.seen.append(t)
            yield t, self.make(t)

    def close(self):
        pass

    def describe(self):
        return "scripted"


def _fake(key, k):
    from contactmip.lvis.sample import Sample
    return Sample(key=key, x0=[0.01 * k, 0.0, 0.1, 0.0], u=[1.0], J_lb=1.0 + k, J_ub=2.0 + k,
                  gap=0.5, status="time_limit", solve_time=0.1, nodes=1, backend="scip",
                  warm_start="lqr", ws_lqr=3.0, ws_learned=float("inf"), resim_cost=2.0 + k,
                  model="cartpole", dt=0.025, N=20, Q=[10.0, 100.0, 1.0, 10.0], R=[0.1],
                  walls=[-1.5, -1.5], mu=[0.5, 0.5], step=k)


def test_budget_cut_rollouts_are_kept_and_a_resume_continues_them(tmp_path):
    """Session 1 ends inside every rollout of iteration 0: the two samples each made are
    committed as partial shards and trained on. Session 2, after a shard was truncated, gets
    the partial rollouts with their Resume and the torn one from its start; every step of every
    rollout is then in the dataset exactly once."""
    from contactmip.lvis.dagger import Resume, Segment
    run = RunDir(tmp_path / "run", config())

    def cut(task):
        return Segment([_fake(f"{task.name}-s{k:03d}", k) for k in (0, 1)],
                       Resume(2, (0.0, 0.1, 0.0, 0.0), "{}"))
    first = train(run, 10.0, ScriptedPool(cut), progress=False)
    names = ["it0000-r00", "it0000-r01", "it0000-r02"]
    assert first == {"iteration": 0, "samples": 6, "trained_on": 6, "partial": names}
    assert run.dataset.tasks() == set()
    torn = run.path / "data" / "it0000-r01.parquet"
    torn.write_bytes(torn.read_bytes()[:100])

    def finish(task):
        start = task.resume.step if task.resume else 0
        return Segment([_fake(f"{task.name}-s{k:03d}", k) for k in range(start, 3)])
    pool = ScriptedPool(finish)
    with pytest.warns(UserWarning, match="it0000-r01.parquet"):
        second = train(RunDir(run.path, config()), 10.0, pool, progress=False, iterations=1)
    assert {t.name: t.resume and t.resume.step for t in pool.seen} == {
        "it0000-r00": 2, "it0000-r01": None, "it0000-r02": 2}
    assert second == {"iteration": 1, "samples": 9, "trained_on": 9, "partial": []}
    keys = sorted(s.key for s in run.dataset.samples())
    assert keys == [f"{n}-s{k:03d}" for n in names for k in range(3)]
    assert (run.path / "data" / "it0000-r01.parquet.torn").exists()


def test_collection_goes_on_while_no_sample_is_usable(tmp_path):
    """Every solve ended without an incumbent: the training round is skipped and logged, not a
    DatasetError that ends the run after its collection."""
    import math

    from contactmip.lvis.dagger import Segment
    from contactmip.lvis.errors import DatasetError
    from contactmip.lvis.run import fit_round
    run = RunDir(tmp_path / "run", config())

    def no_incumbent(task):
        s = _fake(f"{task.name}-s000", 0)
        s.J_ub, s.u = math.inf, [math.nan]
        return Segment([s])
    summary = train(run, 10.0, ScriptedPool(no_incumbent), progress=False, iterations=1)
    assert summary == {"iteration": 1, "samples": 3, "trained_on": 0, "partial": []}
    assert [e["event"] for e in run.events()].count("train_skipped") == 2  # round, final fit
    with pytest.raises(DatasetError, match="no usable samples"):
        fit_round(run, 1)


def test_model_scales_and_the_lqr_prior_are_set_when_a_run_starts(tmp_path):
    """``TrainConfig(scales="model", prior="lqr")``: every net's inputs centred on the nominal
    state and scaled by the model's box; the cost nets carry the LQR cost-to-go, the policy net
    no prior; the config round-trips through config.json."""
    from contactmip.lvis.collect import model_by_name
    from contactmip.lvis.nets import model_input_scaling
    c = replace(config(), train=replace(config().train, scales="model", prior="lqr"),
                nets=("cost", "policy", "upper"))
    run = RunDir(tmp_path / "run", c)
    assert RunDir(run.path).config == c
    cm, L = model_by_name("cartpole")
    shift, scale = model_input_scaling(cm)
    st = run.new_state()
    for name, tr in st["trainers"].items():
        assert np.array_equal(tr.net.in_shift.numpy(), shift)
        assert np.array_equal(tr.net.in_scale.numpy(), scale)
        S = tr.net.prior_S.numpy()
        assert np.allclose(S, 0.5 * (L.S + L.S.T)) if name != "policy" else not S.any()
        assert bool(tr.net.has_prior) == (name != "policy")
