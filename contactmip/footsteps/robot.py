"""Robot parameters of the footstep planner (thesis 2.2.2-2.2.4) and the cost weights.

Defaults are the July-2014 Drake planner (``footstepMISOCP``): two reachability circles per
stance, tangent-line sin/cos sectors, trimmed steps fixed to the initial feet, a plain
displacement cost. :meth:`RobotParams.nov2014` is the later variant (trim to the final pose,
cost on the deviation from a nominal step, circles from step limits).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from .errors import FootstepProblemError

TRIM_MODES = ("initial", "final")
RELATIVE_COSTS = ("displacement", "nominal")


def _floats(name: str, value, owner: str = "robot") -> np.ndarray:
    """``value`` as a finite float array, or a FootstepProblemError naming ``owner: name``."""
    if isinstance(value, (str, dict, bool)) or value is None:
        raise FootstepProblemError(f"{owner}: {name} must be numbers, got {value!r}"[:120])
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise FootstepProblemError(f"{owner}: {name} must be numbers, got {value!r}"[:120]) from None
    if not np.isfinite(arr).all():
        raise FootstepProblemError(f"{owner}: {name} holds NaN or infinite values")
    return arr


def circles_from_step_limits(max_forward: float, max_backward: float, min_width: float,
                             max_width: float) -> tuple[tuple[tuple[float, float], ...], tuple[float, float]]:
    """Centres (right stance) and radii of two equal circles through the step-limit corners.

    Drake ``Biped.getReachabilityCircles`` (Nov 2014 on): both centres at x = forward - backward,
    one circle touching the widest step, the other the narrowest.
    """
    vx = max_forward - max_backward
    mean_width = 0.5 * (min_width + max_width)
    dw = min_width - mean_width
    if dw >= 0:
        raise FootstepProblemError("step limits: min_width must be below max_width")
    r = -(dw ** 2 + (max_forward - vx) ** 2) / (2 * dw)
    return ((vx, max_width - r), (vx, min_width + r)), (r, r)


@dataclass(frozen=True)
class RobotParams:
    """Kinematic limits of one step, in the stance foot's frame.

    ``circles``/``radii``: reachability circles for a RIGHT stance (the next step is left);
    mirrored in y for a left stance (eqs. 2.3-2.6). ``yaw_step``: allowed yaw change of a LEFT
    step (a right step gets the mirror ``[-hi, -lo]``). ``dz``: (down, up) height change limits.
    """

    circles: tuple[tuple[float, float], ...] = ((0.0, -0.15), (0.0, 0.70))  # Drake July 2014
    radii: tuple[float, ...] = (0.55, 0.55)  # footstepMISOCP ellipse_l
    yaw_step: tuple[float, float] = (0.0, np.pi / 8)  # "0 <= yaw(j) - yaw(j-1) <= pi/8"
    dz: tuple[float, float] = (0.25, 0.25)  # nom_downward/upward_step; 0.20 for Atlas
    nom_forward_step: float = 0.25  # sets the trim reward w_trim (footstepMISOCP_grb)
    nominal_width: float = 0.26  # nominal step to the side (cost of the later variant)
    trim_to: str = "initial"  # "initial" (July 2014, thesis eq. 2.10) | "final" (Nov 2014)
    relative_cost: str = "displacement"  # "displacement" | "nominal" (Nov 2014)
    foot_offset: float = 0.15  # feet +-0.15 about a centre pose (goal and start of scenes)

    def __post_init__(self):
        c = _floats("circles", self.circles)
        radii = _floats("radii", self.radii)
        if c.ndim != 2 or c.shape[1] != 2 or radii.shape != (c.shape[0],) or c.shape[0] < 1:
            raise FootstepProblemError("robot: circles must be k (x, y) centres with k radii")
        if radii.min() <= 0:
            raise FootstepProblemError("robot: reachability radii must be positive")
        for name in ("yaw_step", "dz"):
            if _floats(name, getattr(self, name)).shape != (2,):
                raise FootstepProblemError(f"robot: {name} must be two numbers")
        for name in ("nom_forward_step", "nominal_width", "foot_offset"):
            if _floats(name, getattr(self, name)).shape != ():
                raise FootstepProblemError(f"robot: {name} must be a number")
        if self.yaw_step[0] > self.yaw_step[1]:
            raise FootstepProblemError("robot: yaw_step must be (lo, hi) with lo <= hi")
        if min(self.dz) < 0:
            raise FootstepProblemError("robot: dz limits (down, up) must be non-negative")
        if self.trim_to not in TRIM_MODES:
            raise FootstepProblemError(f"robot: trim_to must be one of {TRIM_MODES}")
        if self.relative_cost not in RELATIVE_COSTS:
            raise FootstepProblemError(f"robot: relative_cost must be one of {RELATIVE_COSTS}")

    @classmethod
    def july2014(cls, **changes) -> "RobotParams":
        """The original planner's numbers (Drake's ``footstepMISOCP.m``, July 2014)."""
        return replace(cls(), **changes)

    @classmethod
    def nov2014(cls, max_forward=0.35, max_backward=0.20, min_width=0.18, max_width=0.38,
                **changes) -> "RobotParams":
        """The later variant: circles from step limits (Atlas: centres (0.15, 0.13), (0.15, 0.43),
        r 0.25), trim to the final pose, cost on the deviation from a nominal step."""
        centres, radii = circles_from_step_limits(max_forward, max_backward, min_width, max_width)
        return replace(cls(), circles=centres, radii=radii, trim_to="final",
                       relative_cost="nominal", **changes)

    def stance_circles(self, stance: str) -> np.ndarray:
        """Circle centres (k x 2) in the frame of a ``"right"`` or ``"left"`` stance foot."""
        c = np.asarray(self.circles, dtype=float)
        return c if stance == "right" else c * np.array([1.0, -1.0])

    def yaw_limits(self, foot: str) -> tuple[float, float]:
        """Allowed yaw change of a step of ``foot`` relative to the previous (other) foot."""
        lo, hi = self.yaw_step
        return (lo, hi) if foot == "left" else (-hi, -lo)

    def nominal_step(self, stance: str) -> np.ndarray:
        """The nominal next-foot offset in the stance frame (to the side, no stride)."""
        return np.array([0.0, self.nominal_width if stance == "right" else -self.nominal_width])

    def reach_box(self) -> float:
        """Bound on |dx| and |dy| between consecutive steps implied by the circles, for any
        approximate (c, s) with |c|, |s| <= 1: min_i (|p_x| + |p_y| + d_i)."""
        c = np.abs(np.asarray(self.circles, dtype=float)).sum(axis=1)
        return float(np.min(c + np.asarray(self.radii)))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["circles"] = [list(map(float, p)) for p in self.circles]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RobotParams":
        known = set(cls.__dataclass_fields__)
        unknown = set(d) - known
        if unknown:
            raise FootstepProblemError(f"robot: unknown fields {sorted(unknown)}; known {sorted(known)}")
        d = dict(d)
        if "circles" in d:
            c = _floats("circles", d["circles"])
            if c.ndim != 2:
                raise FootstepProblemError("robot: circles must be a list of (x, y) centres")
            d["circles"] = tuple(tuple(float(v) for v in p) for p in c)
        for k in ("radii", "yaw_step", "dz"):
            if k in d:
                v = _floats(k, d[k])
                if v.ndim != 1:
                    raise FootstepProblemError(f"robot: {k} must be a list of numbers")
                d[k] = tuple(float(x) for x in v)
        return cls(**d)


@dataclass(frozen=True)
class CostWeights:
    """Diagonal weights on (x, y, z, yaw) (thesis 2.2.4: Q_r, Q_g, q_t).

    Defaults are Drake's planner defaults; :meth:`fig22` the Figure 2-2 script's. ``trim``
    (the reward per unused step) defaults, as in ``footstepMISOCP_grb``, to
    ``relative_final[x] * nom_forward_step**2``.
    """

    relative: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 0.05)
    relative_final: tuple[float, float, float, float] = (10.0, 10.0, 10.0, 1.0)
    goal: tuple[float, float, float, float] = (1000.0, 1000.0, 0.0, 100.0)
    trim: float | None = None

    def __post_init__(self):
        for name in ("relative", "relative_final", "goal"):
            w = _floats(name, getattr(self, name), "weights")
            if w.shape != (4,) or (w < 0).any():
                raise FootstepProblemError(f"weights.{name}: four finite non-negative numbers")
        if self.trim is not None and not (_floats("trim", self.trim, "weights").shape == ()
                                          and self.trim >= 0):
            raise FootstepProblemError("weights.trim must be a non-negative number")

    @classmethod
    def fig22(cls) -> "CostWeights":
        """Weights of the Figure 2-2 script (testMISOCP.m)."""
        return cls(relative=(10.0, 10.0, 10.0, 0.5), relative_final=(100.0, 100.0, 100.0, 100.0),
                   goal=(100.0, 100.0, 0.0, 1000.0))

    def trim_reward(self, robot: RobotParams) -> float:
        return float(self.trim) if self.trim is not None else \
            float(self.relative_final[0] * robot.nom_forward_step ** 2)

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict) -> "CostWeights":
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise FootstepProblemError(f"weights: unknown fields {sorted(unknown)}")
        return cls(**{k: (tuple(_floats(k, v, "weights").tolist())
                          if isinstance(v, (list, tuple)) else v) for k, v in d.items()})


__all__ = ["CostWeights", "RobotParams", "circles_from_step_limits"]
