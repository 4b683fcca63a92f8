"""A footstep plan (trimmed steps removed) and its independent check with exact sin and cos.

The plan file format (JSON)::

    {"status", "objective", "bound", "gap", "time", "nodes", "message", "backend",
     "steps": [{"foot": "right"|"left", "pose": [x, y, z, yaw], "region": index}, ...],
     "robot": {"circles": [{"center": [cx, cy], "radius": r}, ...],
               "yaw_step": [lo, hi], "dz": [lo, hi]},
     "settings": {...}, "stats": {...}, "verify": {...}}

The steps start with the two current feet (ordered so that feet alternate); ``circles`` are
those of a right-foot stance (mirror y for a left stance), ``yaw_step`` the yaw change allowed
for a left step (mirror it for a right step), ``dz`` the allowed height change.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from contactmip.outcome import Check, Outcome, Report

from .problem import FootstepProblem, rotation
from .robot import RobotParams
from .trig import check_reachability_approximation


@dataclass(frozen=True)
class Footstep:
    """One foot placement: which foot, its pose and the index of the region it stands in."""

    foot: str
    pose: np.ndarray  # x, y, z, yaw
    region: int | None

    def to_dict(self) -> dict:
        return {"foot": self.foot, "pose": [float(v) for v in self.pose],
                "region": None if self.region is None else int(self.region)}


@dataclass(kw_only=True)
class Plan(Outcome):
    """Steps (the two current feet first), the solver's outcome, and the problem they solve.

    ``settings``: what was asked (gap, time limit, warm start, tightening, threads, the
    back-end's settings);
    ``stats`` (from :class:`~contactmip.outcome.Outcome`): what the run measured.
    """

    steps: list[Footstep]
    backend: str = ""
    problem: FootstepProblem | None = field(default=None, repr=False)
    settings: dict = field(default_factory=dict)

    @property
    def poses(self) -> np.ndarray:
        return np.stack([s.pose for s in self.steps])

    @property
    def n_moves(self) -> int:
        """Steps actually taken (the plan minus the two current feet)."""
        return len(self.steps) - 2

    def verify(self, tol: float = 1e-5) -> Report:
        return verify_plan(self.steps, self.problem, tol)

    def to_dict(self, with_verify: bool = True) -> dict:
        r = self.problem.robot
        d = {**self.summary(), "backend": self.backend,
             "steps": [s.to_dict() for s in self.steps],
             "robot": {"circles": [{"center": [float(c[0]), float(c[1])], "radius": float(rad)}
                                   for c, rad in zip(r.circles, r.radii)],
                       "yaw_step": [float(v) for v in r.yaw_step],
                       "dz": [-float(r.dz[0]), float(r.dz[1])]},
             "settings": self.settings, "stats": self.stats}
        if with_verify:
            d["verify"] = self.verify().to_dict()
        return d

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))


@lru_cache(maxsize=32)
def _approximation(robot: RobotParams) -> Check:
    return check_reachability_approximation(robot)


RULES = ("start", "region", "plane", "reach", "yaw", "dz")


def verify_plan(steps: list[Footstep], problem: FootstepProblem, tol: float = 1e-5) -> Report:
    """Re-check a plan with the exact rotation (eqs. 2.1, 2.3-2.4 and the step limits).

    Each step after the two current feet must lie in its region and on its plane, be reachable
    from the previous step (the circles of that stance foot rotated by its true yaw), turn
    within the yaw limits, change height within dz, and alternate feet. One Check per rule
    holds its worst violation over the plan (m or rad) against ``tol``; ``feet`` and
    ``regions`` say whether the feet alternate and every step has a region, and
    ``approximation`` whether the approximate reachable set of these robot parameters stays
    inside the exact one at every yaw (Fig. 2-5).
    """
    robot = problem.robot
    worst = dict.fromkeys(RULES, 0.0)
    feet, unassigned = [], []
    start = {s.foot: s for s in steps[:2]}
    if len(steps) < 2 or set(start) != {"right", "left"}:
        feet.append("a plan starts with the two current feet, one of each")
    else:
        for foot in ("right", "left"):
            worst["start"] = max(worst["start"],
                                 float(np.abs(start[foot].pose - problem.start(foot)).max()))
    for i in range(1, len(steps)):
        prev, step = steps[i - 1], steps[i]
        if step.foot == prev.foot:
            feet.append(f"step {i}: two {step.foot} steps in a row")
            continue
        if i >= 2:
            if step.region is None or not 0 <= step.region < len(problem.regions):
                unassigned.append(i)
            else:
                region = problem.regions[step.region]
                worst["region"] = max(worst["region"], region.violation(step.pose))
                worst["plane"] = max(worst["plane"], region.plane_error(step.pose))
        centres = robot.stance_circles(prev.foot) @ rotation(prev.pose[3]).T
        dist = np.linalg.norm(step.pose[:2] - prev.pose[:2] - centres, axis=1) - np.asarray(robot.radii)
        lo, hi = robot.yaw_limits(step.foot)
        dyaw = step.pose[3] - prev.pose[3]
        dz = step.pose[2] - prev.pose[2]
        if i >= 2:
            worst["reach"] = max(worst["reach"], float(dist.max()))
            worst["yaw"] = max(worst["yaw"], float(max(lo - dyaw, dyaw - hi)))
            worst["dz"] = max(worst["dz"], float(max(-robot.dz[0] - dz, dz - robot.dz[1])))
    checks = [Check(k, v <= tol, v, tol) for k, v in ((k, max(0.0, v)) for k, v in worst.items())]
    checks.append(Check("feet", not feet, detail="; ".join(feet)))
    checks.append(Check("regions", not unassigned,
                        detail=f"steps {unassigned} have no region" if unassigned else ""))
    checks.append(_approximation(robot))
    return Report(tuple(checks), subject="footstep plan")
