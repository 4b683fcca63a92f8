"""Safe terrain regions for footsteps (thesis 2.2.1, 2.3, 4.1.1, 4.2.1).

Cells are classified safe by a slope filter and by the neighbour height-difference test of the
original Drake code; unsafe and unknown cells become obstacles (cells of a row merged into
rectangles, which is exact); regions are grown with IRIS at automatic seeds (thesis 3.2.1), each
avoiding also the cells off its seed's plane, and each gets a plane fitted to its cells so a
footstep's z follows the terrain. With a footprint the regions live in (x, y, yaw).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy import ndimage

from .cspace import rectangle, yaw_obstacles
from .ellipsoid import Ellipsoid
from .errors import GeometryError, HeightmapError
from .heightmap import MAX_CELLS, MAX_YAW_CELLS, Heightmap, finest_resolution
from .iris import IrisOptions, iris
from .obstacles import ObstacleSet
from .polytope import Polytope


@dataclass(frozen=True)
class TerrainOptions:
    """Terrain classification and segmentation; defaults from the terrain code of Drake's
    footstep planner as used with Atlas (2014-15; thesis 4.1.1) unless noted.

    slope_filter: "gradient" (central differences, what the code used) or "sobel" (the filter
        the thesis names, 2.3 and 4.1.1; normalised so a plane gives its true slope).
    max_slope: cells steeper than this are unsafe (40 degrees).
    max_step: a cell differing from one of its 8 neighbours by this much or more is unsafe
        (0.05 m); None disables the test (thesis text: slope filter only).
    plane_distance, plane_angle: per region, cells farther than 0.025 m from the seed's plane or
        whose normal is more than 10 degrees off it are obstacles too.
    max_regions: cap on the number of regions (our choice, 10; the thesis's cinder-block map
        used seven, Fig. 2-9).
    min_distance: stop seeding when the farthest safe point is nearer than this to obstacles
        and regions: half a foot length (Atlas foot ~0.25 m).
    grid_stride: seed candidates are every `grid_stride`-th safe cell centre (a coarse grid).
    foot: (length, width) of the foot for (x, y, yaw) regions, or None for a point foot and
        (x, y) regions.
    yaw_range, yaw_slices: yaw bounds of (x, y, yaw) regions and the number of slices the
        configuration-space obstacles are built on (our choice: [-pi, pi] in 16 slices).
    """
    slope_filter: Literal["gradient", "sobel"] = "gradient"
    max_slope: float = np.deg2rad(40.0)
    max_step: float | None = 0.05
    plane_distance: float = 0.025
    plane_angle: float = np.deg2rad(10.0)
    max_regions: int = 10
    min_distance: float = 0.125
    grid_stride: int = 2
    foot: tuple[float, float] | None = None
    yaw_range: tuple[float, float] = (-np.pi, np.pi)
    yaw_slices: int = 16
    iris: IrisOptions = IrisOptions()

    def __post_init__(self):
        def bad(name, want):
            raise GeometryError(f"TerrainOptions.{name} must be {want}, got {getattr(self, name)!r}")

        def number(name, lo, hi, lo_open=True):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) \
                    or not np.isfinite(v) or v < lo or (lo_open and v == lo) or v > hi:
                bad(name, f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]")

        def count(name):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                bad(name, "an integer >= 1")

        if self.slope_filter not in ("gradient", "sobel"):
            bad("slope_filter", "'gradient' or 'sobel'")
        number("max_slope", 0.0, np.pi / 2)
        if self.max_step is not None:
            number("max_step", 0.0, np.inf)
        number("plane_distance", 0.0, np.inf)
        number("plane_angle", 0.0, np.pi / 2)
        number("min_distance", 0.0, np.inf, lo_open=False)
        for name in ("max_regions", "grid_stride", "yaw_slices"):
            count(name)
        if self.foot is not None:
            f = np.asarray(self.foot, dtype=float) if np.ndim(self.foot) == 1 else None
            if f is None or f.shape != (2,) or not np.all(np.isfinite(f)) or np.any(f <= 0):
                bad("foot", "None or (length, width), two positive numbers")
        y = np.asarray(self.yaw_range, dtype=float)
        if y.shape != (2,) or not np.all(np.isfinite(y)) or y[0] >= y[1]:
            bad("yaw_range", "(low, high) with low < high")


@dataclass
class TerrainRegion:
    """A safe region A [x, y, yaw] <= b (unit rows; the yaw column is 0 for a point foot) on the
    plane normal^T [x, y, z] = normal^T point."""
    A: np.ndarray
    b: np.ndarray
    normal: np.ndarray
    point: np.ndarray
    polytope: Polytope
    ellipsoid: Ellipsoid
    seed: np.ndarray
    cells: int

    def z_at(self, x, y) -> np.ndarray:
        """Height of the region's plane at (x, y)."""
        n, p = self.normal, self.point
        return p[2] - (n[0] * (np.asarray(x) - p[0]) + n[1] * (np.asarray(y) - p[1])) / n[2]

    def contains(self, x, y, yaw=0.0, tol: float = 1e-9) -> np.ndarray:
        X = np.stack(np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float),
                                         np.asarray(yaw, float)), axis=-1)
        return np.all(X @ self.A.T <= self.b + tol, axis=-1)


@dataclass
class TerrainResult:
    heightmap: Heightmap
    safe: np.ndarray
    regions: list[TerrainRegion] = field(default_factory=list)


def slope_angles(hm: Heightmap, method: str = "gradient") -> np.ndarray:
    """Slope of each cell (radians); NaN where a needed neighbour is unknown."""
    H = hm.heights
    if method == "gradient":
        gy, gx = np.gradient(H, hm.resolution)
    elif method == "sobel":
        Hp = np.pad(H, 1, mode="reflect", reflect_type="odd")   # linear extrapolation at borders
        gx = ndimage.sobel(Hp, axis=1)[1:-1, 1:-1] / (8 * hm.resolution)
        gy = ndimage.sobel(Hp, axis=0)[1:-1, 1:-1] / (8 * hm.resolution)
    else:
        raise GeometryError(f"slope_filter must be 'gradient' or 'sobel', got {method!r}")
    return np.arctan(np.hypot(gx, gy))


def neighbour_steps(hm: Heightmap) -> np.ndarray:
    """Largest |height difference| to the 8 neighbours (inf next to an unknown cell)."""
    H = np.pad(hm.heights, 1, mode="constant", constant_values=np.nan)
    ny, nx = hm.shape
    steps = np.zeros((ny, nx))
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                nb = H[1 + di:1 + di + ny, 1 + dj:1 + dj + nx]
                border = np.zeros_like(nb, dtype=bool)
                if di:
                    border[0 if di < 0 else -1, :] = True
                if dj:
                    border[:, 0 if dj < 0 else -1] = True
                d = np.abs(nb - hm.heights)
                d = np.where(np.isnan(nb) & ~border, np.inf, np.nan_to_num(d, nan=0.0))
                steps = np.maximum(steps, d)
    return steps


def safe_cells(hm: Heightmap, options: TerrainOptions = TerrainOptions()) -> np.ndarray:
    """Boolean map: known, slope < max_slope and (if enabled) every neighbour step < max_step."""
    slope = slope_angles(hm, options.slope_filter)
    safe = np.isfinite(hm.heights) & np.isfinite(slope) & (slope < options.max_slope)
    if options.max_step is not None:
        safe &= neighbour_steps(hm) < options.max_step
    return safe


def cell_rectangles(hm: Heightmap, mask: np.ndarray) -> list[np.ndarray]:
    """The cells of `mask` as rectangles (4, 2), each run of a row merged into one."""
    r = hm.resolution / 2
    out = []
    for i in range(mask.shape[0]):
        row = np.r_[False, mask[i], False].astype(int)
        starts = np.flatnonzero(np.diff(row) == 1)
        ends = np.flatnonzero(np.diff(row) == -1) - 1
        y = hm.ys[i]
        for s, e in zip(starts, ends):
            x0, x1 = hm.xs[s] - r, hm.xs[e] + r
            out.append(np.array([[x0, y - r], [x1, y - r], [x1, y + r], [x0, y + r]]))
    return out


def cell_normals(hm: Heightmap) -> np.ndarray:
    gy, gx = np.gradient(hm.heights, hm.resolution)
    n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares z = a x + b y + c through (k, 3) points: (unit normal, centroid)."""
    if points.shape[0] < 3:
        raise HeightmapError(f"a plane needs at least 3 cells, got {points.shape[0]}")
    M = np.c_[points[:, :2], np.ones(len(points))]
    (a, b, _), *_ = np.linalg.lstsq(M, points[:, 2], rcond=None)
    n = np.array([-a, -b, 1.0])
    return n / np.linalg.norm(n), points.mean(axis=0)


def terrain_regions(hm: Heightmap, options: TerrainOptions = TerrainOptions(),
                    body: tuple[tuple[float, float], list[np.ndarray]] | None = None
                    ) -> TerrainResult:
    """Segment `hm` into safe regions (see module docstring).

    body: optional ((length, width), walls) - the robot's bounding box and the (x, y) polygons it
        must not overlap (Fig. 2-7); it makes the regions (x, y, yaw) like a foot does.
    """
    lower, upper = hm.extent
    yaw_mode = options.foot is not None or body is not None
    limit = MAX_YAW_CELLS if yaw_mode else MAX_CELLS
    if hm.heights.size > limit:
        raise HeightmapError(
            f"a {hm.shape[0]} x {hm.shape[1]} heightmap has more than {limit:,} cells to segment"
            f"{' into (x, y, yaw) regions' if yaw_mode else ''}; use a resolution of at least "
            f"{finest_resolution(lower, upper, limit):.2g} m")
    if options.foot is not None and min(options.foot) > min(upper - lower):
        raise HeightmapError(f"a {options.foot[0]:g} x {options.foot[1]:g} m foot fits nowhere on "
                             f"a {upper[0] - lower[0]:g} x {upper[1] - lower[1]:g} m map at any yaw")
    safe = safe_cells(hm, options)
    if not safe.any():
        raise HeightmapError("no cell of the heightmap is safe")
    ylo, yhi = options.yaw_range
    foot = rectangle(*options.foot) if options.foot is not None else None

    def to_space(polys_xy: list[np.ndarray], corners) -> list[np.ndarray]:
        if not yaw_mode:
            return polys_xy
        if corners is None:                      # point foot: a prism per obstacle
            return [np.vstack([np.c_[P, np.full(len(P), ylo)], np.c_[P, np.full(len(P), yhi)]])
                    for P in polys_xy]
        return yaw_obstacles(polys_xy, corners, ylo, yhi, options.yaw_slices)

    base = to_space(cell_rectangles(hm, ~safe), foot)
    if body is not None:
        base += yaw_obstacles(body[1], rectangle(*body[0]), ylo, yhi, options.yaw_slices)
    bounds = (np.r_[lower, ylo], np.r_[upper, yhi]) if yaw_mode else (lower, upper)
    domain = Polytope.from_box(*bounds)
    dim = domain.dim
    # coarse grid of seed candidates: every stride-th safe cell (x, y), at each slice centre
    centres = hm.centres()
    sub = np.zeros_like(safe)
    sub[::options.grid_stride, ::options.grid_stride] = True
    cand_cells = np.argwhere(safe & sub)
    xy = centres[cand_cells[:, 0], cand_cells[:, 1]]
    if yaw_mode:
        edges = np.linspace(ylo, yhi, options.yaw_slices + 1)
        yaws = 0.5 * (edges[:-1] + edges[1:])
        grid = np.c_[np.repeat(xy, len(yaws), axis=0), np.tile(yaws, len(xy))]
        cells_of = np.repeat(cand_cells, len(yaws), axis=0)
    else:
        grid, cells_of = xy, cand_cells
    base_set = ObstacleSet(base, dim)
    field_ = np.minimum(np.min(domain.b - grid @ domain.A.T, axis=1),
                        base_set.distance_lower_bounds(grid))
    normals = cell_normals(hm)
    points3 = np.concatenate([centres, hm.heights[..., None]], axis=-1)
    regions: list[TerrainRegion] = []
    while len(regions) < options.max_regions:
        j = int(np.argmax(field_))
        if field_[j] < options.min_distance:
            break
        seed = grid[j]
        ci, cj = cells_of[j]
        win = (slice(max(ci - 1, 0), ci + 2), slice(max(cj - 1, 0), cj + 2))
        nb = points3[win][safe[win]]
        n0, p0 = fit_plane(nb)
        off = np.abs((points3 - p0) @ n0) > options.plane_distance
        off |= normals @ n0 < np.cos(options.plane_angle)
        off &= safe
        obstacles = base + to_space(cell_rectangles(hm, off), foot)
        result = iris(ObstacleSet(obstacles, dim), seed, domain, options.iris)
        P = result.region
        on = safe & ~off
        on_pts = points3[on]
        test = (np.c_[on_pts[:, :2], np.full(len(on_pts), seed[2])] if yaw_mode
                else on_pts[:, :2])
        inside = on_pts[P.contains(test)]
        n, p = fit_plane(inside) if len(inside) >= 3 else (n0, p0)
        A = P.A if yaw_mode else np.c_[P.A, np.zeros(P.n_faces)]
        regions.append(TerrainRegion(A, P.b.copy(), n, p, P, result.ellipsoid, seed,
                                     int(len(inside))))
        field_ = np.minimum(field_, P.violation(grid))
    return TerrainResult(hm, safe, regions)
