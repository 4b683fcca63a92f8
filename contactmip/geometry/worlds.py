"""Obstacle worlds for tests, demos and the benchmark, and the user's JSON map format.

FILE.json (read by `World.from_json`, used by `contactmip iris --world FILE.json`):
    {"lower": [x, y, ...], "upper": [x, y, ...],
     "obstacles": [[[x, y, ...], ...], ...],     # each obstacle a list of vertices (convex hull)
     "seeds": [[x, y, ...], ...]}                # optional; automatic seeding fills the rest
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path

import numpy as np

from .errors import GeometryError
from .obstacles import ObstacleSet
from .polytope import Polytope, as_finite


class WorldFileError(GeometryError):
    """A world file is malformed (missing keys, wrong shapes); the message names the field."""


@dataclass
class World:
    """A box domain [lower, upper], convex obstacles (vertex arrays) and optional seeds."""
    lower: np.ndarray
    upper: np.ndarray
    obstacles: list[np.ndarray]
    seeds: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))

    @property
    def dim(self) -> int:
        return self.lower.size

    @property
    def bounds(self) -> Polytope:
        return Polytope.from_box(self.lower, self.upper)

    def obstacle_set(self) -> ObstacleSet:
        return ObstacleSet(self.obstacles, self.dim)

    def to_json(self) -> dict:
        return {"lower": self.lower.tolist(), "upper": self.upper.tolist(),
                "obstacles": [np.asarray(o).tolist() for o in self.obstacles],
                "seeds": np.asarray(self.seeds).reshape(-1, self.dim).tolist()}

    @classmethod
    def from_json(cls, data: dict | str | Path) -> "World":
        """Parse the FILE.json format above (a dict, or a path to a file)."""
        source = "world file"
        if not isinstance(data, dict):
            source = f"world file {data}"
            try:
                data = json.loads(Path(data).read_text())
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise WorldFileError(f"cannot read {source}: {exc}") from exc
        if not isinstance(data, dict):
            raise WorldFileError(f"{source} must hold a JSON object with the keys lower, upper, "
                                 f"obstacles (and optionally seeds), not a {type(data).__name__}")
        for key in ("lower", "upper", "obstacles"):
            if key not in data:
                raise WorldFileError(f"{source} lacks the key {key!r}")
        lower = _numbers("lower", data["lower"], 1)
        upper = _numbers("upper", data["upper"], 1)
        if lower.size < 1 or lower.shape != upper.shape:
            raise WorldFileError(f"lower has {lower.size} entries, upper {upper.size}: give one "
                                 f"per axis, the same number")
        if np.any(upper <= lower):
            raise WorldFileError(f"upper must exceed lower on every axis: lower {lower.tolist()}, "
                                 f"upper {upper.tolist()}")
        if not isinstance(data["obstacles"], list):
            raise WorldFileError("obstacles must be a list of vertex lists")
        obstacles = []
        for i, ob in enumerate(data["obstacles"]):
            V = _numbers(f"obstacle {i}", ob, 2)
            if V.shape[1] != lower.size:
                raise WorldFileError(f"obstacle {i} has dimension {V.shape[1]}, not {lower.size}")
            obstacles.append(V)
        seeds = data.get("seeds")
        seeds = (np.empty((0, lower.size)) if seeds is None or (isinstance(seeds, list) and not seeds)
                 else _numbers("seeds", seeds, 2))
        if seeds.shape[1] != lower.size:
            raise WorldFileError(f"seeds have dimension {seeds.shape[1]}, not {lower.size}")
        return cls(lower, upper, obstacles, seeds)


def _numbers(name: str, value, ndim: int) -> np.ndarray:
    """A finite float array of ``ndim`` dimensions read from JSON, or a WorldFileError."""
    want = "a list of numbers" if ndim == 1 else "a non-empty list of points of one length"
    if isinstance(value, (str, dict)) or value is None:
        raise WorldFileError(f"{name} must be {want}, not {json.dumps(value)[:40]}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise WorldFileError(f"{name} must be {want}, not {json.dumps(value)[:60]}") from None
    if arr.ndim != ndim or (ndim == 2 and arr.shape[0] == 0):
        raise WorldFileError(f"{name} must be {want}, got shape {arr.shape}")
    return as_finite(name, arr, ndim)


def box_vertices(centres: np.ndarray, half_widths: np.ndarray) -> np.ndarray:
    """(N, 2^n, n) corners of axis-aligned boxes."""
    n = centres.shape[1]
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * n, indexing="ij")).reshape(n, -1).T
    return centres[:, None, :] + half_widths[:, None, :] * signs[None]


def _check_counts(n_obstacles: int, dim: int, size: float) -> None:
    if int(n_obstacles) != n_obstacles or n_obstacles < 0:
        raise GeometryError(f"the obstacle count must be an integer >= 0, got {n_obstacles}")
    if int(dim) != dim or dim < 1:
        raise GeometryError(f"the dimension must be an integer >= 1, got {dim}")
    if not (np.isfinite(size) and size > 0):
        raise GeometryError(f"the world size must be a positive number, got {size}")


def random_boxes(rng: np.random.Generator, n_obstacles: int, dim: int, size: float = 10.0,
                 fill: float = 0.3) -> World:
    """Axis-aligned boxes with centres uniform in [0, size]^dim and half-widths uniform in
    [h/2, 3h/2] per axis, h chosen so the summed box volume is `fill` of the domain (our
    benchmark worlds; the issue fixes [0, 10]^d and the counts)."""
    _check_counts(n_obstacles, dim, size)
    h = 0.5 * (fill * size ** dim / max(n_obstacles, 1)) ** (1.0 / dim)
    centres = rng.uniform(0.0, size, (n_obstacles, dim))
    half = rng.uniform(0.5 * h, 1.5 * h, (n_obstacles, dim))
    return World(np.zeros(dim), np.full(dim, size), list(box_vertices(centres, half)),
                 np.empty((0, dim)))


def wafr(rng: np.random.Generator, n_obstacles: int, dim: int, size: float = 10.0) -> World:
    """The WAFR 2014 benchmark of iris-distro: N cubes of half-width N^(-1/d) with centres
    uniform in [0, size]^d, seed at the centre of the domain; a cube covering the seed is
    redrawn so the seed is free."""
    _check_counts(n_obstacles, dim, size)
    seed = np.full(dim, size / 2)
    hw = max(n_obstacles, 1) ** (-1.0 / dim)
    centres = rng.uniform(0.0, size, (n_obstacles, dim))
    while True:
        bad = np.all(np.abs(centres - seed) <= hw, axis=1)
        if not bad.any():
            break
        centres[bad] = rng.uniform(0.0, size, (int(bad.sum()), dim))
    return World(np.zeros(dim), np.full(dim, size),
                 list(box_vertices(centres, np.full((n_obstacles, dim), hw))), seed[None])


def free_points(world: World, obstacles: ObstacleSet, rng: np.random.Generator, k: int,
                max_draws: int = 100_000) -> np.ndarray:
    """k points uniform in the domain outside every obstacle (rejection sampling)."""
    out = []
    for _ in range(max_draws):
        p = rng.uniform(world.lower, world.upper)
        if not obstacles.colliding(p).size:
            out.append(p)
            if len(out) == k:
                return np.array(out)
    raise GeometryError(f"found only {len(out)} of {k} free points in {max_draws} draws")

