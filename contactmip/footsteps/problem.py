"""A footstep planning problem: safe regions, the two current feet, a goal, robot and weights.

A region is ``A [x y yaw]^T <= b`` (unit rows) plus a plane ``n . [x y z] = n . p`` fixing z
(thesis 2.2.1, eq. 2.1). Poses are ``[x, y, z, yaw]``. The scene file format (JSON)::

    {"regions": [{"A": [[ax, ay, ayaw], ...], "b": [...], "normal": [nx, ny, nz],
                  "point": [px, py, pz]}, ...],
     "start": {"right": [x, y, z, yaw], "left": [x, y, z, yaw]},
     "goal": [x, y, z, yaw],                       # centre pose; feet +-foot_offset to the side
     "robot": {...RobotParams fields...},          # optional, July-2014 defaults
     "weights": {...CostWeights fields...},        # optional
     "n_steps": 12, "goal_tolerance": null,        # optional
     "first": "right"}                             # optional: foot of plan index 0
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.optimize import linprog

from .errors import FootstepInfeasible, FootstepProblemError
from .robot import CostWeights, RobotParams

FEET = ("right", "left")


SCENE_KEYS = ("name", "regions", "start", "goal", "robot", "weights", "n_steps", "goal_tolerance",
              "first")
REGION_KEYS = ("A", "b", "normal", "point")


MAX_STEPS = 100  # the model grows linearly in the steps; thesis plans take 10-30


def _finite(v) -> bool:
    """A real number that is finite; a Python int of any size is (np.isfinite refuses ints past
    int64, which a JSON file may hold)."""
    return isinstance(v, (int, np.integer)) or bool(np.isfinite(v))


def _array(name, value, shape):
    if isinstance(value, (str, dict)) or value is None:
        raise FootstepProblemError(f"{name}: expected numbers, got {value!r}"[:120])
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise FootstepProblemError(f"{name}: expected numbers of one shape, got {value!r}"[:120]) \
            from None
    if shape is not None and arr.shape != shape:
        raise FootstepProblemError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise FootstepProblemError(f"{name}: NaN or infinite entries")
    return arr


def rotation(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def polygon_vertices(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Vertices of {x : A x <= b} in 2-D by intersecting every pair of edges (small m)."""
    i, k = np.triu_indices(A.shape[0], 1)
    M = np.stack([A[i], A[k]], axis=1)
    det = np.linalg.det(M)
    ok = np.abs(det) > 1e-12
    pts = np.linalg.solve(M[ok], np.stack([b[i[ok]], b[k[ok]]], axis=1)[..., None])[..., 0]
    pts = pts[np.all(pts @ A.T <= b + 1e-9, axis=1)]
    if not pts.size:
        raise FootstepProblemError("region is empty or unbounded in (x, y)")
    if np.any(np.all(A @ np.array([[1, -1, 0, 0], [0, 0, 1, -1]]) <= 1e-12, axis=0)):
        raise FootstepProblemError("region is unbounded in x or y; bound it")
    return pts


@dataclass(frozen=True, eq=False)
class Region:
    """A convex safe region in (x, y, yaw) with the plane its steps stand on."""

    A: np.ndarray
    b: np.ndarray
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        A = _array("region A", self.A, None)
        if A.ndim != 2 or A.shape[1] != 3:
            raise FootstepProblemError(f"region A must be m x 3 over (x, y, yaw), got {A.shape}")
        b = _array("region b", self.b, (A.shape[0],))
        norms = np.linalg.norm(A, axis=1)
        if (norms < 1e-12).any():
            raise FootstepProblemError("region A has a zero row")
        n = _array("region normal", self.normal, (3,))
        if not np.linalg.norm(n) > 0:
            raise FootstepProblemError("region normal is zero: give the plane's normal")
        if abs(n[2]) < 1e-6 * np.linalg.norm(n):
            raise FootstepProblemError("region plane is vertical (normal z = 0): z is not fixed")
        object.__setattr__(self, "A", A / norms[:, None])
        object.__setattr__(self, "b", b / norms)
        object.__setattr__(self, "normal", n / np.linalg.norm(n))
        object.__setattr__(self, "point", _array("region point", self.point, (3,)))

    @classmethod
    def box(cls, lower, upper, z: float = 0.0, normal=(0.0, 0.0, 1.0)) -> "Region":
        """Axis-aligned box in (x, y) (yaw free), on the plane through height ``z``."""
        lo, hi = np.asarray(lower, float), np.asarray(upper, float)
        if (hi <= lo).any():
            raise FootstepProblemError("region box: upper must exceed lower")
        A = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
        return cls(A, np.array([hi[0], hi[1], -lo[0], -lo[1]]), np.asarray(normal, float),
                   np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), z]))

    def z_at(self, x, y):
        """Height of the region's plane at (x, y)."""
        n, p = self.normal, self.point
        return (n @ p - n[0] * np.asarray(x) - n[1] * np.asarray(y)) / n[2]

    def violation(self, pose) -> float:
        """max(A [x y yaw] - b) (a signed distance for unit rows); <= 0 inside."""
        pose = np.asarray(pose, dtype=float)
        return float(np.max(self.A @ pose[[0, 1, 3]] - self.b))

    def plane_error(self, pose) -> float:
        pose = np.asarray(pose, dtype=float)
        return float(abs(self.normal @ (pose[:3] - self.point)))

    def contains(self, pose, tol: float = 1e-6) -> bool:
        return self.violation(pose) <= tol and self.plane_error(pose) <= tol

    @cached_property
    def bounds(self) -> np.ndarray:
        """[[x_lo, x_hi], [y_lo, y_hi], [yaw_lo, yaw_hi], [z_lo, z_hi]] by LP (yaw may be inf)."""
        out = np.empty((4, 2))
        n = self.normal
        if np.abs(self.A[:, 2]).max() < 1e-12:  # yaw free: bound the 2-D polygon by its vertices
            V = polygon_vertices(self.A[:, :2], self.b)
            z = self.z_at(V[:, 0], V[:, 1])
            return np.array([[V[:, 0].min(), V[:, 0].max()], [V[:, 1].min(), V[:, 1].max()],
                             [-np.inf, np.inf], [z.min(), z.max()]])
        dz = -n[:2] / n[2]  # z = z0 + dz . (x, y)
        for i, cost in enumerate((np.array([1.0, 0, 0]), np.array([0, 1.0, 0]),
                                  np.array([0, 0, 1.0]), np.array([dz[0], dz[1], 0.0]))):
            for side, sign in ((0, 1.0), (1, -1.0)):
                res = linprog(sign * cost, A_ub=self.A, b_ub=self.b, bounds=[(None, None)] * 3,
                              method="highs")
                if res.status == 2:
                    raise FootstepProblemError("region is empty (A [x y yaw] <= b has no point)")
                if res.status == 3:
                    if i == 2:
                        out[i, side] = -sign * np.inf
                        continue
                    raise FootstepProblemError("region is unbounded in x or y; bound it")
                out[i, side] = sign * res.fun
        out[3] += float(n @ self.point / n[2])
        return out

    def translated(self, offset) -> "Region":
        """The region in coordinates shifted by ``offset`` (x, y, z): points p become p + offset."""
        d = np.asarray(offset, dtype=float)
        return Region(self.A, self.b + self.A[:, :2] @ d[:2], self.normal, self.point + d)

    def mirrored(self) -> "Region":
        """The region mirrored in y (y -> -y, yaw -> -yaw)."""
        flip = np.array([1.0, -1.0, -1.0])
        return Region(self.A * flip, self.b, self.normal * np.array([1.0, -1.0, 1.0]),
                      self.point * np.array([1.0, -1.0, 1.0]))

    def to_dict(self) -> dict:
        return {"A": self.A.tolist(), "b": self.b.tolist(), "normal": self.normal.tolist(),
                "point": self.point.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Region":
        if not isinstance(d, dict):
            raise FootstepProblemError(f'a region must be {{"A": [[...]], "b": [...], ...}}, '
                                       f'got {d!r}'[:120])
        missing = {"A", "b"} - set(d)
        if missing:
            raise FootstepProblemError(f"region: missing fields {sorted(missing)}")
        unknown = set(d) - set(REGION_KEYS)
        if unknown:
            raise FootstepProblemError(f"region: unknown fields {sorted(unknown)}; known "
                                       f"{list(REGION_KEYS)}")
        return cls(d["A"], d["b"], d.get("normal", [0, 0, 1]), d.get("point", [0, 0, 0]))


@dataclass(frozen=True, eq=False)
class FootstepProblem:
    """Everything the MIQCQP of thesis 2.2.4 needs. ``n_steps`` counts the free steps (the plan
    also holds the two current feet). ``goal_tolerance`` (m), when set, makes the goal a hard
    constraint on the last step of each foot (xy within that distance of its goal)."""

    regions: tuple[Region, ...]
    start_right: np.ndarray
    start_left: np.ndarray
    goal: np.ndarray
    robot: RobotParams = field(default_factory=RobotParams)
    weights: CostWeights = field(default_factory=CostWeights)
    n_steps: int = 12
    goal_tolerance: float | None = None
    name: str = "footsteps"
    first: str = "right"  # foot of plan index 0 (and of every even index); the plan ends on the other

    def __post_init__(self):
        regions = tuple(self.regions)
        if not regions or not all(isinstance(r, Region) for r in regions):
            raise FootstepProblemError("a problem needs at least one Region")
        object.__setattr__(self, "regions", regions)
        for name in ("start_right", "start_left", "goal"):
            object.__setattr__(self, name, _array(name, getattr(self, name), (4,)))
        n = self.n_steps
        if isinstance(n, bool) or not isinstance(n, (int, float, np.integer, np.floating)) \
                or not _finite(n) or int(n) != n or not 2 <= n <= MAX_STEPS:
            raise FootstepProblemError(f"n_steps must be an integer in [2, {MAX_STEPS}], got {n!r}")
        object.__setattr__(self, "n_steps", int(n))
        if self.first not in FEET:
            raise FootstepProblemError(f"first must be 'right' or 'left', not {self.first!r}")
        tol = self.goal_tolerance
        if tol is not None and (isinstance(tol, bool) or not isinstance(tol, (int, float, np.number))
                                or not (_finite(tol) and tol > 0)):
            raise FootstepProblemError(f"goal_tolerance must be a positive number (or None for a "
                                       f"soft goal), got {tol!r}")
        for foot in FEET:
            pose = self.start(foot)
            if not any(r.contains(pose, 1e-6) for r in regions):
                best = min(range(len(regions)), key=lambda i: regions[i].violation(pose))
                raise FootstepInfeasible(
                    f"start {foot} foot {np.round(pose, 4).tolist()} is outside every safe region "
                    f"(nearest: region {best}, {regions[best].violation(pose):.3g} m outside, "
                    f"plane error {regions[best].plane_error(pose):.3g} m)")

    def start(self, foot: str) -> np.ndarray:
        return self.start_right if foot == "right" else self.start_left

    def goal_foot(self, foot: str) -> np.ndarray:
        """Goal pose of one foot: the goal centre +-foot_offset to the side, same yaw."""
        off = rotation(self.goal[3]) @ np.array([0.0, -self.robot.foot_offset if foot == "right"
                                                 else self.robot.foot_offset])
        return np.array([self.goal[0] + off[0], self.goal[1] + off[1], self.goal[2], self.goal[3]])

    def foot_of(self, j: int) -> str:
        """Foot of plan index j: index 0 is the current ``first`` foot, 1 the other, alternating."""
        return self.first if j % 2 == 0 else FEET[1 - FEET.index(self.first)]

    def with_(self, **changes) -> "FootstepProblem":
        return replace(self, **changes)

    def translated(self, offset) -> "FootstepProblem":
        """The scene in coordinates shifted by ``offset`` (x, y, z); plans shift back exactly."""
        d = np.r_[np.asarray(offset, dtype=float), 0.0]
        return replace(self, regions=tuple(r.translated(d[:3]) for r in self.regions),
                       start_right=self.start_right + d, start_left=self.start_left + d,
                       goal=self.goal + d)

    def mirrored(self) -> "FootstepProblem":
        """The scene mirrored in y: regions, goal, and the feet swapped."""
        def m(p):
            return np.asarray(p) * np.array([1.0, -1.0, 1.0, -1.0])
        return replace(self, regions=tuple(r.mirrored() for r in self.regions),
                       start_right=m(self.start_left), start_left=m(self.start_right),
                       goal=m(self.goal), name=self.name + "-mirrored",
                       first=FEET[1 - FEET.index(self.first)])

    # -- files ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"name": self.name, "regions": [r.to_dict() for r in self.regions],
                "start": {"right": self.start_right.tolist(), "left": self.start_left.tolist()},
                "goal": self.goal.tolist(), "robot": self.robot.to_dict(),
                "weights": self.weights.to_dict(), "n_steps": int(self.n_steps),
                "goal_tolerance": self.goal_tolerance, "first": self.first}

    @classmethod
    def from_dict(cls, d: dict, **overrides) -> "FootstepProblem":
        if not isinstance(d, dict):
            raise FootstepProblemError(f"a scene is a JSON object with the fields {list(SCENE_KEYS)}"
                                       f", not a {type(d).__name__}")
        missing = {"regions", "start", "goal"} - set(d)
        if missing:
            raise FootstepProblemError(f"scene: missing fields {sorted(missing)}")
        unknown = set(d) - set(SCENE_KEYS)
        if unknown:
            raise FootstepProblemError(f"scene: unknown fields {sorted(unknown)}; known "
                                       f"{list(SCENE_KEYS)}")
        if not isinstance(d["regions"], list):
            raise FootstepProblemError('scene: "regions" must be a list of regions')
        for key, kind in (("robot", dict), ("weights", dict), ("name", str), ("first", str)):
            if d.get(key) is not None and not isinstance(d[key], kind):
                raise FootstepProblemError(f'scene: "{key}" must be a JSON '
                                           f'{"object" if kind is dict else "string"}, got '
                                           f'{d[key]!r}'[:120])
        start = d["start"]
        if not isinstance(start, dict) or set(start) != set(FEET):
            raise FootstepProblemError('scene: "start" must be {"right": [x,y,z,yaw], "left": [...]}')
        kw = dict(regions=tuple(Region.from_dict(r) for r in d["regions"]),
                  start_right=start["right"], start_left=start["left"], goal=d["goal"],
                  robot=RobotParams.from_dict(d.get("robot") or {}),
                  weights=CostWeights.from_dict(d.get("weights") or {}),
                  n_steps=d.get("n_steps", 12), goal_tolerance=d.get("goal_tolerance"),
                  name=str(d.get("name", "scene")), first=str(d.get("first", "right")))
        kw.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**kw)

    def save(self, path) -> None:
        try:
            Path(path).write_text(json.dumps(self.to_dict(), indent=1))
        except OSError as err:
            raise FootstepProblemError(f"cannot write the scene to {path}: "
                                       f"{err.strerror or err}") from None

    @classmethod
    def load(cls, path, **overrides) -> "FootstepProblem":
        try:
            d = json.loads(Path(path).read_text())
        except OSError as err:
            raise FootstepProblemError(f"cannot read scene file {path}: {err.strerror or err}") \
                from None
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise FootstepProblemError(f"scene file {path}: not JSON ({err})") from None
        return cls.from_dict(d, **overrides)
