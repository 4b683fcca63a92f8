"""`contactmip uav --world FILE.json`: a user's world read and checked, the plan written as JSON
and CSV, and read back into a result whose exact verification (thesis 3.1.2) runs again."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from cli_runner import run_cli
from contactmip.uav import (PlannerOptions, WorldFileError, load_plan, load_world, plan,
                            save_plan, write_samples)

EXAMPLE = Path(__file__).parents[1] / "contactmip" / "data" / "uav" / "example-world.json"
CORRIDOR = {"lower": [0, 0], "upper": [10, 10],
            "obstacles": [{"lower": [2, 2], "upper": [10, 10]}],      # free space: an L
            "start": {"position": [9, 1], "velocity": [0, 1]}, "goal": [1, 9],
            "regions": [{"A": [[0, 1]], "b": [2]}, {"A": [[1, 0]], "b": [2]}], "pieces": 4}


@pytest.fixture(scope="module")
def solved():
    world = load_world(CORRIDOR)
    opts = PlannerOptions(degree=3, pieces=world.scene.pieces)
    return world, plan(world.safe_regions(), world.boundary, opts)


def test_ready_made_regions_are_clipped_to_the_domain_and_plan(solved):
    world, res = solved
    assert [P.contains(np.array([[9.5, 1.0], [1.0, 9.5]])).tolist() for P in world.regions] == \
        [[True, False], [False, True]]
    assert all(P.is_bounded for P in world.regions)          # half-planes clipped by the domain
    assert res.status == "optimal" and res.verify().ok
    traj = res.trajectory
    assert np.allclose(traj(0.0, 1), [[0, 1]], atol=1e-6)    # the start velocity asked for
    assert np.allclose(traj(traj.duration, 0), [[1, 9]], atol=1e-6)


def test_a_plan_read_back_verifies_the_same(solved, tmp_path):
    _, res = solved
    path = save_plan(res, tmp_path / "plan.json")
    back = load_plan(path)
    assert np.array_equal(back.trajectory.coefficients, res.trajectory.coefficients)
    assert np.array_equal(back.trajectory.durations, res.trajectory.durations)
    assert back.verify().to_dict() == json.loads(path.read_text())["verify"] == res.verify().to_dict()
    assert (back.objective, back.bound, back.region_sequence) == (res.objective, res.bound,
                                                                  res.region_sequence)
    bad = json.loads(path.read_text())       # a piece moved into the obstacle: the check fails
    bad["pieces"][1]["coefficients"][0] = [6.0, 6.0]
    report = load_plan(bad).verify()
    assert not report.ok and "piece 1" in report.failures


def test_the_csv_samples_the_plan_and_its_thrust(solved, tmp_path):
    _, res = solved
    rows = list(csv.DictReader(write_samples(res, tmp_path / "plan.csv", per_piece=60).open()))
    assert len(rows) == 60 * res.trajectory.n_pieces + 1
    t = np.array([float(r["t"]) for r in rows])
    X = np.array([[float(r[k]) for k in ("x", "y")] for r in rows])
    assert np.allclose(X, res.trajectory(t), atol=1e-12)
    a = np.array([[float(r[k]) for k in ("ax", "ay")] for r in rows])
    thrust = np.array([float(r["thrust"]) for r in rows])     # m |a + g z| (2-D: flown at z = 0)
    assert np.allclose(thrust, 0.5 * np.hypot(np.linalg.norm(a, axis=1), 9.81))
    assert np.allclose(np.diff(X, axis=0) / np.diff(t)[:, None],
                       0.5 * (np.array([[float(r["vx"]), float(r["vy"])] for r in rows])[1:]
                              + np.array([[float(r["vx"]), float(r["vy"])] for r in rows])[:-1]),
                       atol=1e-2)   # the trapezoid rule, exact to O(dt^2)


def test_a_region_overlapping_an_obstacle_is_refused():
    world = dict(CORRIDOR, regions=[{"A": [[0, 1]], "b": [2.5]}])
    with pytest.raises(WorldFileError, match=r"regions\[0\] overlaps obstacle 0"):
        load_world(world)


def test_the_shipped_example_runs_from_the_command_line(tmp_path, capsys):
    code, text = run_cli(["uav", "--world", EXAMPLE, "--out", tmp_path], capsys)
    assert code == 0, text
    report = json.loads((tmp_path / "two-rooms-deg3-seed0.json").read_text())
    plan_file = tmp_path / "two-rooms-deg3-seed0-plan.json"
    assert str(plan_file) in report["files"] and load_plan(plan_file).verify().ok
    back = load_plan(plan_file)
    assert np.allclose(back.trajectory(0.0, 1), [[0.5, 0, 0]], atol=1e-6)
    assert (tmp_path / "two-rooms-deg3-seed0-plan.csv").read_text().startswith(
        "t,x,y,z,vx,vy,vz,ax,ay,az,thrust,roll,pitch,yaw,p,q,r")
