"""A UAV plan as files: JSON holding everything ``UAVResult.verify`` needs (so a plan read back is
re-checked exactly, thesis 3.1.2), and a sampled CSV of the flat outputs and the quadrotor state
they fix (thesis 3.1.1, ``flatness``).

plan JSON: {"format": "contactmip-uav-plan", "formulation": "regions" | "faces",
            "basis": {"kind": "legendre", "degree": 3}, "continuity": 2,
            "pieces": [{"duration": s, "region": r, "coefficients": [[c_k per axis], ...]}, ...],
            "regions": [{"A", "b"}, ...] (radius already subtracted), "boundary": {...},
            "obstacles": [{"A", "b"}, ...], "domain": {"A", "b"} | null (faces formulation),
            "status", "cost", "bound", "gap", "time", "nodes", "message", "settings",
            "verify": the Report of UAVResult.verify() when written}
Piece j is sum_k coefficients[k] Phi_k(t) on t in [0, 1], flown over ``duration`` seconds.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..geometry import GeometryError, Polytope
from .basis import Basis
from .errors import PlanFileError, UAVError
from .flatness import flat_state
from .trajectory import BoundaryConditions, PiecewisePolynomial, UAVResult

FORMAT = "contactmip-uav-plan"
ENDS = ("start", "goal", "start_velocity", "start_acceleration", "goal_velocity",
        "goal_acceleration")


def _polytope(P: Polytope) -> dict:
    return {"A": P.A.tolist(), "b": P.b.tolist()}


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def plan_to_dict(result: UAVResult) -> dict:
    """The plan JSON above (``result`` must hold a trajectory)."""
    traj = result.trajectory
    if traj is None:
        raise UAVError(f"no trajectory to write (status {result.status}): {result.message}")
    return {
        "format": FORMAT, "formulation": result.formulation,
        "basis": {"kind": traj.basis.kind, "degree": traj.degree},
        "continuity": result.continuity,
        "pieces": [{"duration": float(d), "region": int(r), "coefficients": C.tolist()}
                   for d, r, C in zip(traj.durations, result.assignment, traj.coefficients)],
        "regions": [_polytope(P) for P in result.regions],
        "boundary": {k: getattr(result.boundary, k).tolist() for k in ENDS},
        "obstacles": [_polytope(P) for P in result.obstacles],
        "domain": _polytope(result.domain) if result.domain is not None else None,
        "status": result.status, "cost": _finite(result.objective), "bound": _finite(result.bound),
        "gap": _finite(result.gap), "time": float(result.time), "nodes": int(result.nodes),
        "message": result.message, "settings": result.settings,
        "verify": result.verify().to_dict(),
    }


def save_plan(result: UAVResult, path: str | Path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(plan_to_dict(result), indent=1, default=str))
    return path


def load_plan(source: str | Path | dict) -> UAVResult:
    """A plan JSON read back as a ``UAVResult``; ``load_plan(path).verify()`` re-checks it
    exactly. A malformed file raises :class:`PlanFileError` naming the field."""
    if not isinstance(source, dict):
        try:
            source = json.loads(Path(source).read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise PlanFileError(f"cannot read plan file {str(source)!r}: {exc}") from None
    d = source
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise PlanFileError(f"not a plan file: it needs \"format\": \"{FORMAT}\"")
    try:
        basis = Basis(d["basis"]["kind"], int(d["basis"]["degree"]))
        pieces = d["pieces"]
        traj = PiecewisePolynomial(basis, [p["coefficients"] for p in pieces],
                                   [p["duration"] for p in pieces])
        regions = [Polytope(r["A"], r["b"]) for r in d["regions"]]
        assignment = np.array([int(p["region"]) for p in pieces])
        if d["formulation"] == "regions" and not ((0 <= assignment) & (assignment < len(regions))).all():
            raise PlanFileError("pieces[].region must index regions")
        result = UAVResult(
            status=d["status"], objective=math.inf if d["cost"] is None else float(d["cost"]),
            bound=-math.inf if d["bound"] is None else float(d["bound"]),
            time=float(d["time"]), nodes=int(d["nodes"]), message=str(d["message"]),
            trajectory=traj, assignment=assignment, regions=regions,
            boundary=BoundaryConditions(*(d["boundary"][k] for k in ENDS)),
            continuity=int(d["continuity"]), formulation=str(d["formulation"]),
            obstacles=[Polytope(o["A"], o["b"]) for o in d["obstacles"]],
            domain=None if d["domain"] is None else Polytope(d["domain"]["A"], d["domain"]["b"]),
            settings=dict(d["settings"]))
    except KeyError as exc:
        raise PlanFileError(f"the plan file lacks the field {exc}") from None
    except (TypeError, ValueError, GeometryError) as exc:
        if isinstance(exc, PlanFileError):
            raise
        raise PlanFileError(f"the plan file is malformed: {exc}") from None
    if result.formulation not in ("regions", "faces"):
        raise PlanFileError(f"formulation must be 'regions' or 'faces', got {result.formulation!r}")
    return result


def write_samples(result: UAVResult, path: str | Path, per_piece: int = 20) -> Path:
    """CSV sampled ``per_piece`` times per piece: t, position, velocity, acceleration, then the
    quadrotor's thrust [N], roll, pitch, yaw [rad] and body rates p, q, r [rad/s] (``flat_state``,
    default QuadrotorParams, yaw 0; a 2-D plan is flown in the plane z = 0)."""
    traj = result.trajectory
    if traj is None:
        raise UAVError(f"no trajectory to sample (status {result.status}): {result.message}")
    tau, x = traj.sample(per_piece)
    v, a = traj(tau, 1), traj(tau, 2)
    fs = flat_state(traj, tau)
    axes = "xyz"[:traj.dim]
    header = (["t"] + list(axes) + [f"v{c}" for c in axes] + [f"a{c}" for c in axes]
              + ["thrust", "roll", "pitch", "yaw", "p", "q", "r"])
    rows = np.column_stack([tau, x, v, a, fs.thrust, fs.euler, fs.body_rates])
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows.tolist())
    return path
