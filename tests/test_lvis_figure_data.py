"""The data behind the LVIS evaluation figures (contactmip.lvis.figure_data) is what the figures
claim, recomputed independently, and `lvis eval` draws every figure from it."""
import json
from types import SimpleNamespace

import numpy as np

from contactmip.lvis import shipped
from contactmip.lvis.collect import model_by_name
from contactmip.lvis.evaluate import grid_axes
from contactmip.lvis.figure_data import cost_to_go_plane, interval_slice, recovery


def test_interval_slice_keeps_each_sample_and_evaluates_both_costs_on_its_line():
    _, L = model_by_name("cartpole")
    samples = [SimpleNamespace(x0=np.array([0, 0, v, 0.0]), J_lb=v * v - 1, J_ub=v * v + 1)
               for v in (3.0, -2.0, 0.5)]
    data = interval_slice(samples, lambda x: np.array([x[2] ** 2]), L)
    assert data.x.tolist() == [3.0, -2.0, 0.5]
    assert data.lower.tolist() == [8.0, 3.0, -0.75] and data.upper.tolist() == [10.0, 5.0, 1.25]
    assert data.line[0] == -2.0 and data.line[-1] == 3.0 and data.line.size == 200
    assert np.allclose(data.learned, data.line ** 2)
    dx = np.zeros((200, 4))
    dx[:, 2] = data.line
    dx -= L.x_star
    assert np.allclose(data.lqr, np.einsum("ki,ij,kj->k", dx, L.S, dx))
    empty = interval_slice([], lambda x: np.array([0.0]), L)
    assert empty.x.size == 0 and (empty.line[0], empty.line[-1]) == (-8.0, 8.0)


def test_cost_to_go_plane_is_indexed_cart_then_pole():
    _, L = model_by_name("cartpole")
    data = cost_to_go_plane(lambda x: np.array([x[2] + 10 * x[3]]), L, grid_axes("cartpole"), n=5)
    assert data.first.tolist() == np.linspace(-8, 8, 5).tolist()
    assert np.allclose(data.second, np.linspace(-np.pi, np.pi, 5))
    assert np.allclose(data.learned, data.first[:, None] + 10 * data.second[None])
    assert data.labels == ("initial v[cart_slide] [m/s]", "initial v[pole_pivot] [rad/s]")
    i, j = 1, 4
    dx = np.array([0, 0, data.first[i], data.second[j]]) - L.x_star
    assert np.isclose(data.lqr[i, j], dx @ L.S @ dx)


def test_recovery_starts_at_its_state_and_lasts_its_seconds():
    cm, L = model_by_name("cartpole")
    traj = recovery(cm, L, x0=(0.0, 0.0, 0.0, 2.0), seconds=0.3)
    assert traj.x.shape == (31, cm.nx) and traj.x[0].tolist() == [0.0, 0.0, 0.0, 2.0]
    assert np.isfinite(traj.x).all()


def test_eval_command_draws_every_figure(tmp_path, capsys):
    from contactmip.app.cli import main
    assert main(["lvis", "eval", "--run", "cartpole", "--grid", "2", "--seconds", "0.2",
                 "--workers", "1", "--slice-samples", "2", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    report = json.loads((tmp_path / "eval.json").read_text())
    assert set(report["figures"]) == {"fig5_4", "fig5_5", "fig5_6", "fig5_7", "fig5_8", "training"}
    for name, path in report["figures"].items():
        head = open(path, "rb").read(6)
        assert head == (b"GIF89a" if name == "fig5_6" else b"\x89PNG\r\n"), (name, head)
    assert report["summary"]["dataset"]["samples"] == shipped.provenance("cartpole")["samples"]
