"""The Parquet dataset: append-only shards, torn shards skipped with a warning, mirroring."""
import numpy as np
import pytest

from contactmip.lvis.dataset import Dataset, TornShardWarning, training_arrays
from contactmip.lvis.errors import DatasetError
from contactmip.lvis.sample import Sample


def fake(key, x0, lb, ub):
    return Sample(key=key, x0=list(x0), u=[1.5], J_lb=lb, J_ub=ub, gap=(ub - lb) / ub,
                  status="optimal", solve_time=0.1, nodes=3, backend="scip", warm_start="lqr",
                  ws_lqr=ub, ws_learned=float("inf"), resim_cost=ub, model="cartpole", dt=0.025,
                  N=20, Q=[10.0, 100.0, 1.0, 10.0], R=[0.1], walls=[-1.5, -1.5], mu=[0.5, 0.5])


def test_append_read_and_torn_shard(tmp_path):
    ds = Dataset(tmp_path / "d")
    a = [fake(f"a-{i}", [i, 0, 0, 0], 1.0 + i, 2.0 + i) for i in range(3)]
    ds.append("a", a)
    ds.append("b", [fake("b-0", [0, 1, 0, 0], 5.0, 6.0)])
    with pytest.raises(DatasetError):
        ds.append("a", a)
    assert ds.manifest()["shards"] == {"a.parquet": {"rows": 3}, "b.parquet": {"rows": 1}}
    got = ds.samples()
    assert [s.key for s in got] == ["a-0", "a-1", "a-2", "b-0"]
    assert got[1] == a[1]
    # a torn shard: the first half of a real one
    raw = (tmp_path / "d" / "b.parquet").read_bytes()
    (tmp_path / "d" / "c.parquet").write_bytes(raw[: len(raw) // 2])
    with pytest.warns(TornShardWarning, match="c.parquet"):
        got = ds.samples()
    assert len(got) == 4 and ds.skipped == ["c.parquet"]
    assert not list((tmp_path / "d").glob("*.tmp"))


def test_mirror_doubles_with_negated_states_and_inputs():
    s = [fake(f"k{i}", [0.1 * i, 0.2, -0.3, 0.4], 1.0, 2.0) for i in range(10)]
    X, T, U, val = training_arrays(s, mirror=False)
    Xm, Tm, Um, valm = training_arrays(s, mirror=True)
    assert np.array_equal(Xm[10:], -X) and np.array_equal(Um[10:], -U)
    assert np.array_equal(Tm[10:], T) and np.array_equal(valm[10:], val)


def test_validation_split_is_about_a_fifth_and_stable():
    s = [fake(f"it0000-r{r:02d}-s{k:03d}", [k, 0, 0, 0], 1.0, 2.0) for r in range(4) for k in range(100)]
    _, _, _, val = training_arrays(s, val_frac=0.2)
    assert 0.14 < val.mean() < 0.26
    _, _, _, again = training_arrays(s[::-1], val_frac=0.2)
    assert np.array_equal(again[::-1], val)


def test_run_wall_time_counts_sessions_only():
    from contactmip.lvis.evaluate import _wall_seconds
    ev = [{"event": "start", "time": 0.0}, {"event": "rollout", "time": 50.0},  # killed
          {"event": "start", "time": 100.0}, {"event": "train", "time": 130.0},
          {"event": "stop", "time": 160.0}, {"event": "train", "time": 900.0}]  # a later 'fit'
    assert _wall_seconds(ev) == 50.0 + 60.0
