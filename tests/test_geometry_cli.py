"""`contactmip iris` and `contactmip terrain`: files written in the documented formats."""
import json

import numpy as np
from scipy.optimize import linprog

from contactmip.app.cli import main


def test_iris_cli_on_a_user_map(tmp_path):
    world = {"lower": [0, 0], "upper": [10, 10],
             "obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]], [[1, 7], [3, 7], [2, 9]]],
             "seeds": [[1.0, 1.0]]}
    path = tmp_path / "map.json"
    path.write_text(json.dumps(world))
    assert main(["iris", "--world", str(path), "--regions", "3", "--out", str(tmp_path)]) == 0
    out = json.loads((tmp_path / "regions.json").read_text())
    assert len(out["regions"]) == 3 and out["regions"][0]["seed"] == [1.0, 1.0]
    assert (tmp_path / "regions.png").stat().st_size > 0
    for reg in out["regions"]:
        A, b = np.array(reg["A"]), np.array(reg["b"])
        C, d = np.array(reg["ellipsoid"]["C"]), np.array(reg["ellipsoid"]["d"])
        assert np.all(np.linalg.norm(A @ C, axis=1) + A @ d <= b + 1e-9)
        for V in map(np.array, world["obstacles"]):   # depth of the obstacle into the region
            k = len(V)
            res = linprog(np.r_[np.zeros(k), -1], A_ub=np.hstack([A @ V.T, np.ones((len(b), 1))]),
                          b_ub=b, A_eq=np.r_[np.ones(k), 0][None], b_eq=[1],
                          bounds=[(0, None)] * k + [(None, None)], method="highs")
            assert -res.fun <= 1e-7


def test_iris_cli_reports_a_bad_file(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"lower": [0, 0], "upper": [1, 1]}))
    assert main(["iris", "--world", str(path), "--out", str(tmp_path)]) == 2
    assert "obstacles" in capsys.readouterr().err


def test_terrain_cli(tmp_path):
    assert main(["terrain", "--resolution", "0.1", "--regions", "3", "--out", str(tmp_path)]) == 0
    regions = json.loads((tmp_path / "terrain_regions.json").read_text())["regions"]
    assert regions and all(len(r["A"][0]) == 3 for r in regions)
    assert (tmp_path / "terrain.png").stat().st_size > 0
