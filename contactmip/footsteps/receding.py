"""Receding-horizon footstep planning (thesis 2.2.5: short plans at real-time rates while
walking): plan a few steps, take the first ones, replan from the new stance, warm-started by
the rest of the previous plan."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import FootstepProblemError
from contactmip.outcome import Report

from .plan import Footstep, verify_plan
from .planner import plan_footsteps
from .problem import FootstepProblem


@dataclass
class RecedingResult:
    """Executed steps (the two start feet first), and per replan: solve time, gap, warm start.

    Not an :class:`~contactmip.outcome.Outcome`: a walk proves no bound of its own, each replan's
    does (its ``solves`` entry)."""

    steps: list[Footstep]
    problem: FootstepProblem
    solves: list[dict] = field(default_factory=list)
    reached: bool = False

    def verify(self, tol: float = 1e-5) -> Report:
        return verify_plan(self.steps, self.problem, tol)

    @property
    def times(self) -> np.ndarray:
        return np.array([s["time"] for s in self.solves])


def receding_horizon(problem: FootstepProblem, horizon: int = 4, execute: int = 2,
                     max_replans: int = 40, goal_tolerance: float = 0.05, shift: bool = True,
                     start="auto", **solve_kw) -> RecedingResult:
    """Walk ``problem`` by replanning ``horizon`` (2-6) steps and executing ``execute`` of them.

    Each replan starts from the last two executed steps (the stance foot last) with the same
    regions, goal and weights; ``shift`` warm-starts it with the unexecuted rest of the
    previous plan (else ``start``, a ``warm_start`` of :func:`plan_footsteps`). Stops when
    both feet are within ``goal_tolerance`` of their goal poses or a plan takes no step.
    """
    if not 2 <= horizon <= 12 or not 1 <= execute <= horizon:
        raise FootstepProblemError("receding horizon: need 2 <= horizon <= 12, 1 <= execute <= horizon")
    steps = [Footstep(problem.first, problem.start(problem.first), None),
             Footstep(problem.foot_of(1), problem.start(problem.foot_of(1)), None)]
    for s in list(steps):
        steps[steps.index(s)] = Footstep(s.foot, s.pose, next(i for i, r in enumerate(problem.regions)
                                                           if r.contains(s.pose, 1e-6)))
    result = RecedingResult(steps, problem)
    rest: list[Footstep] = []
    for _ in range(max_replans):
        a, b = steps[-2], steps[-1]
        feet = {a.foot: a.pose, b.foot: b.pose}
        sub = problem.with_(start_right=feet["right"], start_left=feet["left"], first=a.foot,
                            n_steps=horizon, name=f"{problem.name}-rh")
        ws = rest if shift and rest else start
        plan = plan_footsteps(sub, warm_start=ws, **solve_kw)
        result.solves.append({"time": plan.time, "gap": plan.gap, "status": plan.status,
                              "moves": plan.n_moves, "warm_start": plan.stats.get("warm_start"),
                              "from": "shifted" if ws is rest else
                              (start if isinstance(start, str) else "none" if start is None else "given")})
        moves = plan.steps[2:]
        if not moves:
            break
        steps.extend(moves[:execute])
        rest = moves[execute:]
        last = {s.foot: s.pose for s in steps[-2:]}
        if all(np.linalg.norm(last[f][:2] - problem.goal_foot(f)[:2]) <= goal_tolerance for f in last):
            result.reached = True
            break
    return result
