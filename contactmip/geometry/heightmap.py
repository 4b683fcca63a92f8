"""Heightmaps (thesis 2.3, 4.1.1): a grid of terrain heights, NaN = unknown, and a heightmap built
by ray-casting boxes from above (the thesis's simulated cinder-block terrain)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import HeightmapError
from .polytope import as_finite

# a standard cinder block (m): the DRC terrain blocks
CINDER_BLOCK = (0.397, 0.194, 0.146)
MAX_CELLS = 200_000     # the cinder-block course at 4 mm; segmenting 135k cells takes ~8 s
MAX_YAW_CELLS = 5_000   # (x, y, yaw) regions (a foot): 3.9k cells take 12 s, 8.6k 40 s


@dataclass(frozen=True)
class Heightmap:
    """heights[i, j] is the terrain height at x = origin[0] + j * resolution,
    y = origin[1] + i * resolution (cell centres); NaN marks an unknown cell."""
    heights: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        H = np.asarray(self.heights, dtype=float)
        if H.ndim != 2 or min(H.shape) < 2:
            raise HeightmapError(f"heights must be a 2-D grid of at least 2 x 2, got {H.shape}")
        if np.any(np.isinf(H)):
            raise HeightmapError("heights hold infinite values (use NaN for unknown cells)")
        if np.all(np.isnan(H)):
            raise HeightmapError("every cell of the heightmap is unknown (NaN)")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise HeightmapError(f"resolution must be a positive number, got {self.resolution}")
        as_finite("origin", self.origin, 1)
        object.__setattr__(self, "heights", H)

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape

    @property
    def xs(self) -> np.ndarray:
        return self.origin[0] + self.resolution * np.arange(self.shape[1])

    @property
    def ys(self) -> np.ndarray:
        return self.origin[1] + self.resolution * np.arange(self.shape[0])

    def centres(self) -> np.ndarray:
        """(ny, nx, 2) cell-centre coordinates."""
        X, Y = np.meshgrid(self.xs, self.ys)
        return np.stack([X, Y], axis=-1)

    @property
    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) corners of the area the cells cover."""
        h = self.resolution / 2
        return (np.array([self.xs[0] - h, self.ys[0] - h]),
                np.array([self.xs[-1] + h, self.ys[-1] + h]))

    def height_at(self, xy) -> np.ndarray:
        """Height of the cell containing each (x, y) (NaN off the map)."""
        P = np.atleast_2d(np.asarray(xy, dtype=float))
        j = np.rint((P[:, 0] - self.origin[0]) / self.resolution).astype(int)
        i = np.rint((P[:, 1] - self.origin[1]) / self.resolution).astype(int)
        ok = (i >= 0) & (i < self.shape[0]) & (j >= 0) & (j < self.shape[1])
        out = np.full(P.shape[0], np.nan)
        out[ok] = self.heights[i[ok], j[ok]]
        return out


@dataclass(frozen=True)
class OrientedBox:
    """A box of `size` (x, y, z extents) centred at `centre`, rotated by roll-pitch-yaw `rpy`."""
    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def rotation(self) -> np.ndarray:
        r, p, y = self.rpy
        Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
        Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
        Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        return Rz @ Ry @ Rx


def finest_resolution(lower, upper, max_cells: int) -> float:
    """The finest cell size (rounded up to two digits) giving at most ``max_cells`` cells on
    [lower, upper]: the root of (w/r + 1)(h/r + 1) = max_cells."""
    w, h = np.asarray(upper, dtype=float) - np.asarray(lower, dtype=float)
    r = ((w + h) + np.sqrt((w + h) ** 2 + 4 * max_cells * w * h)) / (2 * max_cells)
    unit = 10.0 ** (np.floor(np.log10(r)) - 1)
    return float(np.ceil(r / unit) * unit)


def raycast_heightmap(boxes: list[OrientedBox], lower, upper, resolution: float,
                      ground: float | None = 0.0, max_cells: int = MAX_CELLS) -> Heightmap:
    """Cast a vertical ray down at every cell centre of [lower, upper] (x, y) and keep the highest
    box surface hit (slab test in each box's frame); cells hitting no box get `ground`
    (None = unknown, NaN). A map of more than `max_cells` cells is refused before any cast."""
    lo, hi = as_finite("lower", lower, 1), as_finite("upper", upper, 1)
    if lo.shape != (2,) or hi.shape != (2,) or np.any(hi <= lo):
        raise HeightmapError(f"the mapped area needs (x, y) corners with upper > lower, got "
                             f"{lo.tolist()} and {hi.tolist()}")
    if isinstance(resolution, bool) or not (np.isfinite(resolution) and resolution > 0):
        raise HeightmapError(f"resolution must be a positive number, got {resolution}")
    cells = np.prod(np.floor((hi - lo) / resolution) + 1)
    if cells > max_cells:
        raise HeightmapError(f"a {hi[0] - lo[0]:g} x {hi[1] - lo[1]:g} m map at resolution "
                             f"{resolution:g} m has {cells:.3g} cells, more than {max_cells:,}; "
                             f"use a resolution of at least {finest_resolution(lo, hi, max_cells):.2g} m")
    nx = int(np.floor((hi[0] - lo[0]) / resolution)) + 1
    ny = int(np.floor((hi[1] - lo[1]) / resolution)) + 1
    X, Y = np.meshgrid(lo[0] + resolution * np.arange(nx), lo[1] + resolution * np.arange(ny))
    top = max([b.centre[2] + np.linalg.norm(b.size) for b in boxes], default=0.0) + 1.0
    origins = np.stack([X.ravel(), Y.ravel(), np.full(X.size, top)], axis=1)
    best = np.full(X.size, -np.inf)
    for box in boxes:
        R = box.rotation()
        half = np.asarray(box.size) / 2
        o = (origins - np.asarray(box.centre)) @ R           # ray origins in the box frame
        u = R.T @ np.array([0.0, 0.0, -1.0])                 # ray direction in the box frame
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-half - o) / u, (half - o) / u
        parallel = np.abs(u) < 1e-15
        inside = np.abs(o) <= half                   # a parallel slab: all of t, or none
        t1 = np.where(parallel, np.where(inside, -np.inf, np.inf), t1)
        t2 = np.where(parallel, np.where(inside, np.inf, np.inf), t2)
        t_near = np.minimum(t1, t2).max(axis=1)
        t_far = np.maximum(t1, t2).min(axis=1)
        hit = (t_near <= t_far) & (t_far >= 0)
        best = np.where(hit, np.maximum(best, top - t_near), best)
    heights = np.where(np.isfinite(best), best, np.nan if ground is None else ground)
    return Heightmap(heights.reshape(ny, nx), resolution, (float(lo[0]), float(lo[1])))


def cinderblock_scene() -> tuple[list[OrientedBox], np.ndarray, np.ndarray]:
    """A DRC-style course (thesis 4.1.1, Fig. 4-1): flat blocks, a two-layer step and a field of
    blocks tilted 15 degrees; returns (boxes, lower, upper) of the mapped area."""
    L, W, H = CINDER_BLOCK
    boxes = []
    for k in range(4):                                   # one layer, blocks laid flat, 2 x 4
        for j in range(2):
            boxes.append(OrientedBox((1.0 + L / 2 + j * L, -2 * W + W / 2 + k * W, H / 2), CINDER_BLOCK))
    for k in range(4):                                   # second layer further on
        boxes.append(OrientedBox((1.0 + 1.5 * L, -2 * W + W / 2 + k * W, 1.5 * H), CINDER_BLOCK))
    tilt = np.deg2rad(15)
    for j in range(2):                                   # tilted blocks
        for k in range(4):
            sign = 1 if (j + k) % 2 == 0 else -1
            boxes.append(OrientedBox((2.2 + L / 2 + j * L, -2 * W + W / 2 + k * W, H / 2 + 0.03),
                             CINDER_BLOCK, (0.0, sign * tilt, 0.0)))
    return boxes, np.array([0.5, -0.6]), np.array([3.3, 0.6])
