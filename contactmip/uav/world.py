"""A user's UAV world from a JSON file, in the conventions of the IRIS map format
(``contactmip.geometry.worlds``: a box domain ``lower``/``upper``, convex obstacles as vertex
lists, optional IRIS seeds), plus what the planner needs (thesis 3.2, eq. 3.21):

    {"lower": [x, y, z], "upper": [x, y, z],           # the domain, 2-D or 3-D
     "obstacles": [[[x, y, z], ...],                    # a vertex list (its convex hull), or
                   {"lower": [...], "upper": [...]}],   # an axis-aligned box
     "start": [x, y, z] | {"position": [...], "velocity": [...], "acceleration": [...]},
     "goal":  the same (velocity and acceleration default to zero),
     "seeds": [[x, y, z], ...],                         # optional: IRIS seeds after start, goal
     "regions": [{"A": [[...]], "b": [...]}, ...],      # optional: ready-made regions A x <= b
     "n_regions": 6, "pieces": 6, "radius": 0.0,        # optional: regions to grow, pieces,
     "name": "my-world"}                                # robot radius, a name for the outputs

Without ``regions`` the safe regions are grown by IRIS from the start, the goal and the seeds,
then automatically (thesis 3.2.1) up to ``n_regions`` (default: start, goal and seeds, + 2); ``regions`` as written
by ``contactmip iris`` (its regions.json entries) are used as given, clipped to the domain, and
each must be obstacle-free. Every check runs here, before any region is grown or any solve.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
from pathlib import Path

import numpy as np

from ..geometry import GeometryError, ObstacleSet, Polytope
from ..geometry.iris import certify_region
from .errors import WorldFileError
from .scenes import Scene, boxes
from .trajectory import BoundaryConditions

KEYS = ("lower", "upper", "obstacles", "start", "goal", "seeds", "regions", "n_regions", "pieces",
        "radius", "name")
MAX_REGIONS = 100   # regions to grow, as `contactmip uav --regions`
MAX_PIECES = 100


@dataclass
class UAVWorld:
    """A world file read and checked: the scene (domain, obstacles, seeds, counts, radius), the
    boundary conditions and the ready-made regions (empty: IRIS grows them)."""

    scene: Scene
    boundary: BoundaryConditions
    regions: list[Polytope] = field(default_factory=list)

    def safe_regions(self) -> list[Polytope]:
        """The given regions, or IRIS regions grown from the seeds (``Scene.grow_regions``)."""
        if self.regions:
            self.scene.regions = list(self.regions)
            return self.scene.regions
        return self.scene.grow_regions()


def load_world(source: str | Path | dict) -> UAVWorld:
    """Read and check a world (a path to a JSON file, or the parsed dict): every error is a
    :class:`WorldFileError` naming the field."""
    name = "world"
    if not isinstance(source, dict):
        name = Path(source).stem
        try:
            text = Path(source).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise WorldFileError(f"cannot read world file {str(source)!r}: "
                                 f"{getattr(exc, 'strerror', None) or exc}") from None
        try:
            source = json.loads(text)
        except json.JSONDecodeError as exc:
            raise WorldFileError(f"world file {str(source)!r} is not valid JSON: {exc}") from None
    data = source
    if not isinstance(data, dict):
        raise WorldFileError(f"a world file holds a JSON object with the keys lower, upper, "
                             f"obstacles, start, goal; not a {type(data).__name__}")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise WorldFileError(f"unknown key {unknown[0]!r}; a world file has {', '.join(KEYS)}")
    for key in ("lower", "upper", "start", "goal"):
        if key not in data:
            raise WorldFileError(f"the world file lacks the key {key!r}")
    lower, upper = _vector("lower", data["lower"]), _vector("upper", data["upper"])
    n = lower.size
    if n not in (2, 3):
        raise WorldFileError(f"lower has {n} coordinates: a UAV world is 2-D or 3-D")
    if upper.size != n:
        raise WorldFileError(f"upper has {upper.size} coordinates, lower {n}: give one per axis")
    if np.any(upper <= lower):
        i = int(np.flatnonzero(upper <= lower)[0])
        raise WorldFileError(f"the domain is empty: upper[{i}] = {upper[i]:g} is not above "
                             f"lower[{i}] = {lower[i]:g}")
    obstacles = _obstacles(data.get("obstacles", []), n)
    try:
        obs = ObstacleSet(obstacles, n)
    except GeometryError as exc:
        raise WorldFileError(f"obstacles: {exc}") from None
    radius = _number("radius", data.get("radius", 0.0), 0.0)
    ends = {key: _end(key, data[key], n) for key in ("start", "goal")}
    for key, (p, _, _) in ends.items():
        if np.any(p < lower) or np.any(p > upper):
            raise WorldFileError(f"{key}.position {p.tolist()} lies outside the domain "
                                 f"[{lower.tolist()}, {upper.tolist()}]")
        inside, near = obs.colliding(p), obs.colliding(p, radius)
        if near.size:
            where = "inside" if inside.size else f"within the radius {radius:g} of"
            raise WorldFileError(f"{key}.position {p.tolist()} lies {where} obstacle "
                                 f"{int((inside if inside.size else near)[0])}")
    seeds = _points("seeds", data.get("seeds", []), n)
    for i, s in enumerate(seeds):
        if np.any(s < lower) or np.any(s > upper) or obs.colliding(s).size:
            raise WorldFileError(f"seeds[{i}] {s.tolist()} lies outside the domain or in an obstacle")
    regions = _regions(data.get("regions", []), n, Polytope.from_box(lower, upper), obs)
    n_regions = _count("n_regions", data.get("n_regions", min(len(seeds) + 4, MAX_REGIONS)),
                       MAX_REGIONS)
    pieces = _count("pieces", data.get("pieces", 6), MAX_PIECES)
    label = data.get("name", name)
    if not isinstance(label, str) or not label or any(c in label for c in "/\\\0"):
        raise WorldFileError(f"name must be a non-empty string without slashes, got {label!r}")
    (p0, v0, a0), (p1, v1, a1) = ends["start"], ends["goal"]
    boundary = BoundaryConditions(p0, p1, v0, a0, v1, a1)
    scene = Scene(label, lower, upper, obstacles, p0, p1, n_regions,
                  np.vstack([p0, p1, seeds]), pieces=pieces, radius=radius)
    return UAVWorld(scene, boundary, regions)


def _array(name: str, value, ndim: int) -> np.ndarray:
    """A finite float array of ``ndim`` dimensions read from JSON, or a WorldFileError."""
    want = "a list of numbers" if ndim == 1 else "a list of points (lists of numbers)"
    bad = f"{name} must be {want}, not {json.dumps(value)[:60]}"
    if isinstance(value, (str, dict, bool)) or value is None:
        raise WorldFileError(bad)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise WorldFileError(bad) from None
    if arr.ndim != ndim or arr.size == 0:
        raise WorldFileError(f"{name} must be {want}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise WorldFileError(f"{name} holds NaN or infinite entries")
    return arr


def _vector(name: str, value, n: int | None = None) -> np.ndarray:
    v = _array(name, value, 1)
    if n is not None and v.size != n:
        raise WorldFileError(f"{name} has {v.size} coordinates; the world is {n}-D")
    return v


def _points(name: str, value, n: int) -> np.ndarray:
    if isinstance(value, list) and not value:
        return np.empty((0, n))
    P = _array(name, value, 2)
    if P.shape[1] != n:
        raise WorldFileError(f"{name} are {P.shape[1]}-D points; the world is {n}-D")
    return P


def _number(name: str, value, least: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < least:
        raise WorldFileError(f"{name} must be a finite number >= {least:g}, got {value!r}")
    return float(value)


def _count(name: str, value, most: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= most:
        raise WorldFileError(f"{name} must be an integer in [1, {most}], got {value!r}")
    return value


def _obstacles(value, n: int) -> list[np.ndarray]:
    if not isinstance(value, list):
        raise WorldFileError("obstacles must be a list of vertex lists or {lower, upper} boxes")
    out = []
    for i, ob in enumerate(value):
        name = f"obstacles[{i}]"
        if isinstance(ob, dict):
            if set(ob) != {"lower", "upper"}:
                raise WorldFileError(f"{name}: a box has exactly the keys lower and upper, got "
                                     f"{sorted(ob)}")
            lo, hi = _vector(f"{name}.lower", ob["lower"], n), _vector(f"{name}.upper", ob["upper"], n)
            if np.any(hi <= lo):
                raise WorldFileError(f"{name}: upper must exceed lower on every axis")
            out.extend(boxes([(lo, hi)]))
        else:
            V = _array(name, ob, 2)
            if V.shape[1] != n:
                raise WorldFileError(f"{name} has {V.shape[1]}-D vertices; the world is {n}-D")
            out.append(V)
    return out


def _end(key: str, value, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, acceleration) of ``start`` or ``goal``."""
    if not isinstance(value, dict):
        return _vector(key, value, n), np.zeros(n), np.zeros(n)
    extra = sorted(set(value) - {"position", "velocity", "acceleration"})
    if extra or "position" not in value:
        raise WorldFileError(f"{key} has the keys position (required), velocity, acceleration; "
                             f"got {sorted(value)}")
    return tuple(_vector(f"{key}.{k}", value[k], n) if k in value else np.zeros(n)
                 for k in ("position", "velocity", "acceleration"))


def _regions(value, n: int, domain: Polytope, obs: ObstacleSet) -> list[Polytope]:
    """Ready-made regions, clipped to the domain; each non-empty, full-dimensional and clear of
    every obstacle (certified after a shrink of 1e-6 of the world's scale, so a region that only
    touches an obstacle passes)."""
    if not isinstance(value, list):
        raise WorldFileError("regions must be a list of {A, b} objects")
    scale = max(1.0, float(np.abs(domain.b).max()))
    out = []
    for i, r in enumerate(value):
        name = f"regions[{i}]"
        if not isinstance(r, dict) or "A" not in r or "b" not in r:
            raise WorldFileError(f"{name} must be an object with A (rows) and b")
        A, b = _array(f"{name}.A", r["A"], 2), _vector(f"{name}.b", r["b"])
        if A.shape[1] != n or A.shape[0] != b.size:
            raise WorldFileError(f"{name}: A is {A.shape[0]} x {A.shape[1]} and b has {b.size} "
                                 f"entries; A needs {n} columns and one row per entry of b")
        try:
            P = Polytope(A, b).intersection(domain)
            width = P.chebyshev_ball[1]
        except GeometryError as exc:
            raise WorldFileError(f"{name}: {exc}") from None
        if width <= 1e-6 * scale:
            raise WorldFileError(f"{name} is empty or flat inside the domain")
        clear = certify_region(Polytope(P.A, P.b - 1e-6 * scale), obs)
        if not clear.all():
            raise WorldFileError(f"{name} overlaps obstacle {int(np.flatnonzero(~clear)[0])}")
        out.append(P)
    return out
