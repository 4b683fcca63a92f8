"""The trained cart-pole LVIS runs shipped with the package (thesis 5.4.1 grid; 5.5 with the wall
distance as an input): each matches its provenance, loads, and reproduces its stored evaluation
on a few grid cells."""
import json
import shutil

import numpy as np
import pytest

from contactmip.lvis import shipped
from contactmip.lvis.errors import RunDirError
from contactmip.lvis.evaluate import EvalTask
from contactmip.lvis.nets import at_env
from contactmip.lvis.run import RunDir


def test_cartpole_is_shipped_and_matches_its_provenance():
    assert "cartpole" in shipped.names()
    report = shipped.check("cartpole")
    assert report.ok, report.failures
    assert report.failures == [] and report["dataset_hash"].ok and report["nets"].ok
    prov = shipped.provenance("cartpole")
    assert prov["train_command"].startswith("contactmip lvis train")
    assert len(prov["code_version"]) == 40
    stored = prov["evaluation"]["controllers"]
    assert stored["LVIS"]["stabilised"] > stored["MPC + LQR"]["stabilised"]


def _cells(runs, k=2):
    """Per controller: the k stabilised runs farthest below the threshold and the k failed runs
    with the highest cost (a cell on the edge could flip on another machine's rounding)."""
    ok = sorted((r for r in runs if r["stabilised"]), key=lambda r: r["cost"])[:k]
    bad = sorted((r for r in runs if not r["stabilised"] and not r["failed"]),
                 key=lambda r: -r["cost"])[:k]
    return ok + bad


@pytest.mark.parametrize("controller", ["LVIS", "MPC + LQR", "policy net"])
def test_shipped_run_reproduces_its_stored_evaluation(controller):
    stored = shipped.stored_eval("cartpole")
    nets = RunDir(shipped.resolve("cartpole")).nets()
    cells = _cells(stored["runs"][controller])
    assert cells
    task = EvalTask("check", controller, nets, tuple(tuple(r["x0"]) for r in cells),
                    tuple(r["index"] for r in cells), stored["summary"]["seconds"])
    for old, new in zip(cells, task.run()):
        assert new["stabilised"] == old["stabilised"]
        assert new["cost"] == pytest.approx(old["cost"], rel=1e-6)
        assert np.allclose(new["final"], old["final"], atol=1e-6)


def test_the_wall_distance_run_is_shipped_and_matches_its_provenance():
    """Thesis 5.5 (Fig. 5-14): the run with the wall distance as a net input."""
    report = shipped.check("cartpole-walls")
    assert report.ok, report.failures
    ev = shipped.provenance("cartpole-walls")["evaluation"]
    assert ev["parameter"] == "wall_distance" and abs(ev["fig5_14"]["slope"] / 0.5 - 1) <= 0.2
    assert {e["value"] for e in ev["environments"]} >= {0.4, 0.5, 2.0, 2.5}


@pytest.mark.parametrize("distance", [0.5, 2.5])
def test_the_wall_distance_run_reproduces_its_stored_evaluation(distance):
    """LVIS at a trained (0.5 m) and an untrained (2.5 m) distance: the net sees d, and the
    plant and the one-step problem have their walls there."""
    stored = shipped.stored_eval("cartpole-walls")
    key = next(k for k in stored["runs_env"] if float(k.split("=")[1]) == distance)
    runs = stored["runs_env"][key]["LVIS"]
    cells = _cells(runs)
    assert cells
    nets = at_env(RunDir(shipped.resolve("cartpole-walls")).nets(), (distance,))
    task = EvalTask("check", "LVIS", nets, tuple(tuple(r["x0"]) for r in cells),
                    tuple(r["index"] for r in cells), stored["summary"]["seconds"],
                    env=(("wall_distance", distance),))
    for old, new in zip(cells, task.run()):
        assert new["stabilised"] == old["stabilised"]
        assert new["cost"] == pytest.approx(old["cost"], rel=1e-6)
        assert np.allclose(new["final"], old["final"], atol=1e-6)


def test_resolve_names_what_is_shipped():
    with pytest.raises(RunDirError, match="cartpole"):
        shipped.resolve("no-such-run")


def test_dataset_hash_sees_a_changed_shard(tmp_path):
    data = shipped.resolve("cartpole") / "data"
    copy = tmp_path / "data"
    shutil.copytree(data, copy)
    assert shipped.dataset_hash(copy) == shipped.dataset_hash(data)
    shard = sorted(copy.glob("*.parquet"))[0]
    shard.write_bytes(shard.read_bytes() + b"\0")
    assert shipped.dataset_hash(copy) != shipped.dataset_hash(data)


def test_eval_command_takes_the_shipped_name(tmp_path, capsys):
    """`contactmip lvis eval --run cartpole` evaluates the shipped run (a 2 x 2 grid, 0.2 s)."""
    import json

    from contactmip.app.cli import main
    assert main(["lvis", "eval", "--run", "cartpole", "--grid", "2", "--seconds", "0.2",
                 "--workers", "1", "--no-figures", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["controllers"]["LVIS"]["runs"] == 4
    assert summary["dataset"]["samples"] == shipped.provenance("cartpole")["samples"]


def test_package_makes_a_shipped_run_that_checks(tmp_path, monkeypatch):
    """Packaging the shipped run again (into a scratch data folder) gives a run whose provenance
    re-derives: same dataset hash, samples and stored grid."""
    src = tmp_path / "src"
    shutil.copytree(shipped.resolve("cartpole"), src)
    prov = shipped.provenance("cartpole")
    monkeypatch.setattr(shipped, "ROOT", tmp_path / "data")
    shipped.package(src, "again", src, prov["train_command"], prov["eval_command"],
                    prov["code_version"])
    assert shipped.names() == ["again"]
    assert shipped.check("again").ok
    again = shipped.provenance("again")
    assert again["dataset_hash"] == prov["dataset_hash"]
    assert again["evaluation"] == prov["evaluation"]
    path = shipped.resolve("again") / "provenance.json"       # a provenance that overstates
    path.write_text(json.dumps({**again, "samples": again["samples"] + 1}))
    report = shipped.check("again")
    assert report.failures == ["samples"] and report["samples"].detail.endswith(
        f"against {again['samples'] + 1}")
