"""LVIS on the planar humanoid (thesis 5.4.2): the nullspace LQR stands under small pushes, and
a tiny DAgger run makes checked interval samples and resumes after a kill with nothing lost or
duplicated."""
import warnings

import numpy as np
import pytest

from contactmip.contact import Simulator, load_model, lqr
from contactmip.lvis.capture import capture
from contactmip.lvis.dagger import DaggerConfig, iteration_tasks
from contactmip.lvis.nets import MLP, TrainConfig
from contactmip.lvis.run import RunConfig, RunDir, train
from run_kill import kill_after_first_shard

CONFIG = """
from contactmip.lvis.dagger import DaggerConfig
from contactmip.lvis.nets import TrainConfig
from contactmip.lvis.run import RunConfig
from contactmip.lvis.sample import SampleConfig
# a node limit bounds each solve on a loaded machine; the one-step ticks get 0.3 s each
cfg = RunConfig(model="humanoid", seed=5,
                sample=SampleConfig(time_limit=2.0, params=(("limits/nodes", 5),)),
                dagger=DaggerConfig.for_model("humanoid", rollouts=2, steps=2,
                                              onestep_time_limit=0.3),
                train=TrainConfig(epochs=1, batch_size=8))
"""


def config():
    ns = {}
    exec(CONFIG, ns)
    return ns["cfg"]


@pytest.fixture(scope="module")
def cm():
    return load_model("humanoid")


def standing(cm, x, tol_theta=0.05):
    """Upright, at the nominal height, nearly at rest, both feet on the floor."""
    q, v = x[: cm.n], x[cm.n:]
    feet = cm.robot.point_positions(q, ["l_foot", "r_foot"])
    return (abs(q[2]) < tol_theta and abs(q[1] - cm.x_star[1]) < 0.02
            and np.abs(v[:3]).max() < 0.05 and np.abs(feet[:, 1]).max() < 2e-3)


@pytest.mark.parametrize("push", [(0.2, 0.0), (-0.2, 0.0), (0.0, 0.5)])
def test_nullspace_lqr_stands_under_small_pushes(cm, push):
    x0 = cm.x_star.copy()
    x0[cm.n], x0[cm.n + 2] = push
    assert capture(cm, x0).captured  # a push it should recover from without a step (5.4.2)
    traj = Simulator(cm, dt=0.01, relinearize=True).rollout(x0, lqr(cm), 200)
    assert standing(cm, traj.x[-1])


def test_nullspace_lqr_falls_under_a_large_push(cm):
    """The check above can fail: a 1 m/s push, outside the capture region, topples the LQR."""
    x0 = cm.x_star.copy()
    x0[cm.n] = 1.0
    assert not capture(cm, x0).captured
    traj = Simulator(cm, dt=0.01, relinearize=True).rollout(x0, lqr(cm), 200)
    assert not standing(cm, traj.x[-1])


def test_humanoid_dagger_setup(cm, tmp_path):
    cfg = RunConfig(model="humanoid")
    assert cfg.hidden == (48, 48) and RunConfig().hidden == (24, 24)
    d = DaggerConfig.for_model("humanoid")
    assert DaggerConfig.for_model("cartpole") == DaggerConfig()
    assert TrainConfig.for_model("cartpole") == TrainConfig()
    assert (d.rollouts, d.steps, d.v_sigmas) == (3, 25, (3.0,))
    assert d.pushed == ("base_y", "base_z", "base_theta") and d.q_sigma == 0.0
    t = TrainConfig.for_model("humanoid")
    assert (t.epochs, t.weight_decay, t.scales, t.prior) == (30, 1e-3, "model", "lqr")
    # a user's copy of the model file under its own name gets the set-up the file declares
    from contactmip.contact.spec import model_path
    src = model_path("humanoid")
    text = src.read_text().replace('name = "humanoid"', 'name = "my_biped"').replace(
        'urdf = "../urdf/humanoid.urdf"', f'urdf = "{src.parent.parent / "urdf" / "humanoid.urdf"}"')
    (tmp_path / "my_biped.toml").write_text(text)
    assert DaggerConfig.for_model(str(tmp_path / "my_biped.toml")) == d
    assert TrainConfig.for_model(str(tmp_path / "my_biped.toml")) == t
    assert RunConfig(model=str(tmp_path / "my_biped.toml")).hidden == (48, 48)
    assert DaggerConfig.for_model("humanoid", steps=5).steps == 5
    # the original's 3 i / 10 at iteration i = 1..10 (our iterations count from 0), then 3
    assert [d.sigma(i, 0) for i in (0, 1, 9, 20)] == pytest.approx([0.3, 0.6, 3.0, 3.0])
    assert [d.sigma(4, r) for r in range(3)] == pytest.approx([1.5] * 3)
    assert all(d.sigma(i + 1, 0) >= d.sigma(i, 0) for i in range(30))
    tasks = iteration_tasks(12, 3, MLP(cm.nx, 1, (48, 48)).numpy(), cfg.sample, d, "humanoid")
    X = np.array([t.x0 for t in tasks])
    assert np.array_equal(X[:, : cm.n], np.tile(cm.x_star[: cm.n], (3, 1)))  # nominal posture
    v = X[:, cm.n:]
    assert (v[:, 3:] == 0).all() and (v[:, :3] != 0).all()  # only the base is pushed
    with pytest.raises(ValueError, match="not joints"):
        iteration_tasks(0, 3, MLP(cm.nx, 1).numpy(), cfg.sample,
                        DaggerConfig(pushed=("knee",)), "humanoid")
    # a stored config (JSON lists) reads back equal to the one written
    assert RunConfig.from_dict(RunConfig(model="humanoid", dagger=d).to_dict()) == \
        RunConfig(model="humanoid", dagger=d)


@pytest.mark.slow
def test_humanoid_run_samples_checked_and_resumes_after_a_kill(tmp_path):
    path = tmp_path / "run"
    before = kill_after_first_shard(path, CONFIG, cap=900)
    data = path / "data"
    assert len(before) == 1, "the kill should land inside iteration 0"
    run = RunDir(path, config())
    summary = train(run, 10.0, _pool(), progress=False, iterations=1)
    for name, raw in before.items():  # the committed shard is untouched
        assert (data / name).read_bytes() == raw
    assert run.dataset.tasks() == {"it0000-r00", "it0000-r01"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        samples = run.dataset.samples()
    keys = [s.key for s in samples]
    assert len(keys) == len(set(keys)) and summary["samples"] == len(samples)
    for task in run.dataset.tasks():  # each rollout's steps are 0..k without gaps
        steps = sorted(s.step for s in samples if s.key.startswith(task))
        assert steps == list(range(len(steps)))
    cm = load_model("humanoid")
    for s in samples:  # the interval checks of thesis 5.3.2, re-read from the stored samples
        assert s.status != "check_failed", s.warm_start
        assert s.model == "humanoid" and len(s.x0) == cm.nx and s.N == 10 and s.dt == 0.05
        assert s.J_lb <= s.J_ub * (1 + 1e-6) + 1e-9
        if s.usable:
            assert abs(s.J_ub - s.resim_cost) <= 1e-3 + 1e-3 * abs(s.resim_cost)
            assert np.all(np.abs(s.u) <= cm.u_hi + 1e-9)
    assert any(s.usable for s in samples)
    assert run.load_state()["iteration"] == 1


def _pool():
    from contactmip.lvis.collect import LocalPool
    return LocalPool(1)
