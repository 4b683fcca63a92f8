"""Figures of IRIS regions, the automatic seeding sequence (thesis Fig. 3-4 (b)-(e)) and terrain
segmentation (thesis Fig. 2-9, 4-5); each function saves one PNG."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from ..geometry.ellipsoid import Ellipsoid  # noqa: E402
from ..geometry.polytope import Polytope  # noqa: E402


def _hull2d(V):
    return V[ConvexHull(V).vertices]


def _ellipse(E: Ellipsoid, k: int = 100):
    t = np.linspace(0, 2 * np.pi, k)
    return (E.C @ np.stack([np.cos(t), np.sin(t)])).T + E.d


def draw_2d(ax, obstacles, regions, ellipsoids=(), seeds=(), bounds: Polytope | None = None):
    if bounds is not None:
        B = _hull2d(bounds.vertices)
        ax.fill(*B.T, facecolor="none", edgecolor="k", lw=1)
    # one collection for all obstacles: a patch each takes minutes for thousands of them
    ax.add_collection(PolyCollection([_hull2d(np.asarray(V)) for V in obstacles], color="0.35"))
    ax.autoscale_view()
    colours = plt.cm.tab10(np.arange(max(len(regions), 1)) % 10)
    for P, c in zip(regions, colours):
        ax.fill(*_hull2d(P.vertices).T, facecolor=(*c[:3], 0.3), edgecolor=c, lw=1.5)
    for E, c in zip(ellipsoids, colours):
        ax.plot(*_ellipse(E).T, color=c, lw=1, ls="--")
    for s in seeds:
        ax.plot(*s[:2], "k*", ms=8)
    ax.set_aspect("equal")


def _faces3d(V):
    hull = ConvexHull(V)
    return [V[s] for s in hull.simplices]


def draw_3d(ax, obstacles, regions):
    faces = [f for V in obstacles for f in _faces3d(np.asarray(V))]
    if faces:
        ax.add_collection3d(Poly3DCollection(faces, color="0.4", alpha=0.5))
    colours = plt.cm.tab10(np.arange(max(len(regions), 1)) % 10)
    for P, c in zip(regions, colours):
        ax.add_collection3d(Poly3DCollection(_faces3d(P.vertices), facecolor=(*c[:3], 0.25),
                                             edgecolor=c, lw=0.3))


def plot_regions(path: Path, obstacles, regions, ellipsoids=(), seeds=(), bounds=None,
                 title: str = "") -> Path:
    """Obstacles (grey), regions (coloured), ellipsoids (dashed) and seeds (stars)."""
    dim = regions[0].dim if regions else np.asarray(obstacles[0]).shape[1]
    fig = plt.figure(figsize=(7, 7))
    if dim == 2:
        ax = fig.add_subplot(111)
        draw_2d(ax, obstacles, regions, ellipsoids, seeds, bounds)
    else:
        ax = fig.add_subplot(111, projection="3d")
        draw_3d(ax, obstacles, regions)
        if bounds is not None:
            V = bounds.vertices
            ax.set_xlim(V[:, 0].min(), V[:, 0].max())
            ax.set_ylim(V[:, 1].min(), V[:, 1].max())
            ax.set_zlim(V[:, 2].min(), V[:, 2].max())
    ax.set_title(title)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_seeding(path: Path, seeding, obstacles, bounds: Polytope) -> Path:
    """Thesis Fig. 3-4 (b)-(e): one panel per region, showing the distance field over the
    coarse grid that chose its seed, the seed, and the regions so far (2-D)."""
    steps = seeding.steps
    fig, axes = plt.subplots(1, len(steps), figsize=(4 * len(steps), 4), squeeze=False)
    for k, (ax, step) in enumerate(zip(axes[0], steps)):
        f = np.maximum(step.field, 0)
        ax.scatter(*seeding.grid[:, :2].T, c=f, s=6, cmap="viridis")
        done = [s.result.region for s in steps[:k + 1]]
        draw_2d(ax, obstacles, done, [s.result.ellipsoid for s in steps[:k + 1]], [step.seed],
                bounds)
        label = "given seed" if np.isnan(step.distance) else f"distance {step.distance:.2f}"
        ax.set_title(f"({'bcdefghij'[k % 10]}) region {k + 1}: {label}")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_terrain(path: Path, result) -> Path:
    """Heightmap, safe cells, and the regions (an (x, y, yaw) region drawn at its seed's yaw)."""
    hm = result.heightmap
    lo, hi = hm.extent
    ext = (lo[0], hi[0], lo[1], hi[1])
    fig, axes = plt.subplots(1, 3, figsize=(15, 5), layout="constrained")
    im = axes[0].imshow(hm.heights, origin="lower", extent=ext, cmap="terrain")
    fig.colorbar(im, ax=axes[0], shrink=0.6, label="height (m)", location="bottom")
    axes[0].set_title("heightmap")
    axes[1].imshow(result.safe, origin="lower", extent=ext, cmap="RdYlGn", vmin=0, vmax=1)
    axes[1].set_title("safe cells")
    axes[2].imshow(hm.heights, origin="lower", extent=ext, cmap="Greys", alpha=0.5)
    colours = plt.cm.tab10(np.arange(max(len(result.regions), 1)) % 10)
    for r, c in zip(result.regions, colours):
        A, b = r.A, r.b
        if np.any(A[:, 2] != 0):            # slice of an (x, y, yaw) region at its seed's yaw
            b = b - A[:, 2] * r.seed[2]
        V = Polytope(A[:, :2], b).vertices
        axes[2].fill(*_hull2d(V).T, facecolor=(*c[:3], 0.35), edgecolor=c, lw=1.5)
        axes[2].plot(*r.seed[:2], "k.", ms=6)
    axes[2].set_title(f"{len(result.regions)} safe regions")
    for ax in axes:
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
