"""Automatic seeding of IRIS regions (thesis 3.2.1, Fig. 3-4 (b)-(e)).

A coarse grid covers the bounds; the distance of a grid point is min over the domain walls, the
obstacles and the regions found so far of the signed face distance max_i (a_i^T x - b_i) (unit
rows: a lower bound on the Euclidean distance, negative inside). The next seed is the farthest
grid point; repeat until `max_regions` regions exist or the best distance falls below
`min_distance`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import GeometryError
from .iris import IrisOptions, IrisResult, as_bounds, iris
from .obstacles import as_obstacle_set
from .polytope import Polytope, as_finite


MAX_GRID_POINTS = 1_000_000      # about 12 s of distance fields with 30 obstacles in 2-D


@dataclass(frozen=True)
class SeedingOptions:
    """Options of `auto_seed`.

    max_regions: stop after this many regions (thesis 3.2.1 stops at a fixed count; Fig. 3-4
        uses 4).
    grid_points: grid points per axis (an int, or one per axis), at cell centres; the thesis
        says "a coarse grid" without a number (our choice 20).
    min_distance: stop when the farthest grid point is nearer than this (the terrain code
        stopped below half a foot length; 0 = stop only when no free grid point is left).
    """
    max_regions: int = 4
    grid_points: int | tuple[int, ...] = 20
    min_distance: float = 0.0

    def __post_init__(self):
        if isinstance(self.max_regions, bool) or int(self.max_regions) != self.max_regions \
                or self.max_regions < 1:
            raise GeometryError(f"max_regions must be an integer >= 1, got {self.max_regions}")
        counts = np.asarray(self.grid_points)
        if counts.dtype.kind not in "iu" or counts.ndim > 1 or np.any(counts < 1):
            raise GeometryError(f"grid_points must be an integer >= 1 (or one per axis), got "
                                f"{self.grid_points}")
        if not (np.isfinite(self.min_distance) and self.min_distance >= 0):
            raise GeometryError(f"min_distance must be a finite number >= 0, got {self.min_distance}")


@dataclass
class SeedingStep:
    """One seeded region, with the distance field over the grid that chose its seed."""
    seed: np.ndarray
    distance: float
    result: IrisResult
    field: np.ndarray


@dataclass
class SeedingResult:
    grid: np.ndarray                 # (G, n) grid points inside the bounds
    steps: list[SeedingStep]

    @property
    def regions(self) -> list[Polytope]:
        return [s.result.region for s in self.steps]


def grid_over(bounds: Polytope, grid_points) -> np.ndarray:
    """Cell centres of a regular grid over the bounding box of `bounds`, kept if inside."""
    V = bounds.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    try:
        counts = np.broadcast_to(np.asarray(grid_points, dtype=int), lo.shape)
    except ValueError:
        raise GeometryError(f"grid_points gives {np.size(grid_points)} counts for a "
                            f"{lo.size}-D domain") from None
    if np.any(counts < 1):
        raise GeometryError(f"grid_points must be >= 1 per axis, got {counts.tolist()}")
    total = float(np.prod(counts.astype(float)))
    if total > MAX_GRID_POINTS:
        raise GeometryError(f"a grid of {' x '.join(map(str, counts.tolist()))} points exceeds "
                            f"{MAX_GRID_POINTS:,} points; use fewer grid points per axis")
    axes = [lo[i] + (np.arange(c) + 0.5) * (hi[i] - lo[i]) / c for i, c in enumerate(counts)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, lo.size)
    return G[bounds.contains(G)]


def auto_seed(obstacles, bounds, options: SeedingOptions = SeedingOptions(),
              iris_options: IrisOptions = IrisOptions(), seeds=()) -> SeedingResult:
    """Regions from the given `seeds` first (thesis Fig. 3-4 (b), (c)), then automatic seeds
    at the farthest grid point until `options.max_regions` regions (Fig. 3-4 (d), (e))."""
    if not (np.isfinite(iris_options.margin) and iris_options.margin >= 0):
        raise GeometryError(f"the IRIS margin must be a finite number >= 0, got "
                            f"{iris_options.margin} (a negative one lets regions overlap obstacles)")
    dim = (bounds.dim if isinstance(bounds, Polytope) else np.asarray(bounds[0]).size)
    domain = as_bounds(bounds, dim)
    obs = as_obstacle_set(obstacles, dim)
    grid = grid_over(domain, options.grid_points)
    field = np.minimum(np.min(domain.b - grid @ domain.A.T, axis=1),
                       obs.distance_lower_bounds(grid))
    given = as_finite("seeds", np.reshape(seeds, (-1, dim)), 2) if len(seeds) else np.empty((0, dim))
    steps: list[SeedingStep] = []
    while len(steps) < options.max_regions:
        if len(steps) < len(given):
            seed, dist = given[len(steps)], float("nan")
        else:
            if not grid.size:
                break
            j = int(np.argmax(field))
            dist = float(field[j])
            if dist <= max(options.min_distance, 0.0):
                break
            seed = grid[j]
        result = iris(obs, seed, domain, iris_options)
        steps.append(SeedingStep(seed, dist, result, field.copy()))
        if result.region is not None:
            field = np.minimum(field, result.region.violation(grid))
    return SeedingResult(grid, steps)
