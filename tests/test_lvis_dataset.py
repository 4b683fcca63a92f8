"""The Parquet dataset: append-only shards, torn shards skipped with a warning and not counted as
done, partial shards extended whole, shards of the first format still read, mirroring."""
import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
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
    # a torn shard is not done, and writing its task again moves the torn file aside
    assert ds.tasks() == {"a", "b"} and ds.partial() == {}
    ds.append("c", [fake("c-0", [0, 2, 0, 0], 1.0, 3.0)])
    assert ds.tasks() == {"a", "b", "c"}
    assert (tmp_path / "d" / "c.parquet.torn").read_bytes() == raw[: len(raw) // 2]
    assert [s.key for s in ds.samples()] == ["a-0", "a-1", "a-2", "b-0", "c-0"]


def test_a_truncated_shard_of_a_task_is_redone(tmp_path):
    ds = Dataset(tmp_path)
    ds.append("t", [fake(f"t-{i}", [i, 0, 0, 0], 1.0, 2.0) for i in range(5)])
    path = tmp_path / "t.parquet"
    path.write_bytes(path.read_bytes()[:-20])  # the footer is gone
    assert ds.tasks() == set() and ds.partial() == {}
    with pytest.warns(TornShardWarning):
        assert ds.samples() == []
    ds.append("t", [fake("t-0", [0, 0, 0, 0], 1.0, 2.0)])
    assert ds.tasks() == {"t"} and len(ds.samples()) == 1


def test_partial_task_is_extended_as_one_shard(tmp_path):
    ds = Dataset(tmp_path)
    first = [fake(f"r-s{k:03d}", [k, 0, 0, 0], 1.0, 2.0) for k in range(2)]
    resume = {"step": 2, "x": [0.1, 0, 0, 0], "rng": "{}"}
    ds.append("r", first, resume)
    assert ds.tasks() == set() and ds.partial() == {"r": resume}
    assert ds.manifest()["shards"]["r.parquet"] == {"rows": 2, "partial": True}
    with pytest.raises(DatasetError, match="duplicated"):
        ds.append("r", first[1:])  # a continuation that repeats a step
    rest = [fake(f"r-s{k:03d}", [k, 0, 0, 0], 1.0, 2.0) for k in range(2, 5)]
    ds.append("r", rest)
    assert ds.tasks() == {"r"} and ds.partial() == {}
    assert [s.key for s in ds.samples()] == [f"r-s{k:03d}" for k in range(5)]
    assert list(tmp_path.glob("*.parquet")) == [tmp_path / "r.parquet"]
    with pytest.raises(DatasetError, match="already written"):
        ds.append("r", [fake("r-s009", [0, 0, 0, 0], 1.0, 2.0)])


def test_a_crash_while_extending_keeps_the_previous_version(tmp_path, monkeypatch):
    ds = Dataset(tmp_path)
    ds.append("r", [fake("r-s000", [0, 0, 0, 0], 1.0, 2.0)], {"step": 1, "x": [0] * 4, "rng": ""})
    before = (tmp_path / "r.parquet").read_bytes()

    def dies_mid_write(table, where):
        with open(where, "wb") as f:
            f.write(b"PAR1 half a file")
        raise OSError("disk full")
    monkeypatch.setattr(pq, "write_table", dies_mid_write)
    with pytest.raises(OSError):
        ds.append("r", [fake("r-s001", [0, 0, 0, 0], 1.0, 2.0)])
    assert (tmp_path / "r.parquet").read_bytes() == before
    assert [s.key for s in Dataset(tmp_path).samples()] == ["r-s000"]
    assert Dataset(tmp_path).partial()["r"]["step"] == 1


def test_a_manifest_that_does_not_parse_is_written_afresh(tmp_path):
    ds = Dataset(tmp_path)
    ds.append("a", [fake("a-0", [0, 0, 0, 0], 1.0, 2.0)])
    (tmp_path / "manifest.json").write_text("{ edited by hand")
    ds.append("b", [fake("b-0", [0, 0, 0, 0], 1.0, 2.0)])
    assert ds.manifest()["shards"] == {"a.parquet": {"rows": 1}, "b.parquet": {"rows": 1}}


def test_shards_of_the_first_format_are_whole_tasks(tmp_path):
    """Shards written before partial shards existed have no metadata (a run of that format is
    in use): they read as complete tasks."""
    rows = [fake(f"it0000-r00-s{k:03d}", [k, 0, 0, 0], 1.0, 2.0).row() for k in range(3)]
    pq.write_table(pa.Table.from_pylist(rows), tmp_path / "it0000-r00.parquet")
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"format": 1, "shards": {"it0000-r00.parquet": {"rows": 3}}}))
    ds = Dataset(tmp_path)
    assert ds.tasks() == {"it0000-r00"} and ds.partial() == {}
    assert [s.key for s in ds.samples()] == [r["key"] for r in rows]


def test_a_shard_that_holds_no_samples_is_skipped_like_a_torn_one(tmp_path):
    pq.write_table(pa.table({"a": [1, 2]}), tmp_path / "foreign.parquet")
    ds = Dataset(tmp_path)
    with pytest.warns(TornShardWarning, match="foreign.parquet"):
        assert ds.samples() == []
    assert ds.tasks() == set()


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
