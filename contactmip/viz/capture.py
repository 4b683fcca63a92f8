"""Fig. 5-12: the zero-step capture region (``contactmip.lvis.capture``) drawn over the grids
of stabilised runs of some controllers, side by side."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from contactmip.errors import InputError  # noqa: E402


def _edges(c: np.ndarray) -> np.ndarray:
    """Cell edges around the centres ``c`` (evenly spaced or not)."""
    mid = (c[1:] + c[:-1]) / 2 if c.size > 1 else np.array([])
    first = c[0] - (mid[0] - c[0] if mid.size else 0.5)
    last = c[-1] + (c[-1] - mid[-1] if mid.size else 0.5)
    return np.concatenate([[first], mid, [last]])


def _boundary(mask: np.ndarray, ye: np.ndarray, xe: np.ndarray):
    """Segments between cells inside and outside ``mask`` (rows along y, columns along x)."""
    m = np.pad(mask, 1)
    segs = []
    for i in range(m.shape[0] - 1):
        for j in range(m.shape[1] - 1):
            if m[i, j + 1] != m[i + 1, j + 1] and 0 <= j < mask.shape[1]:  # horizontal edge
                segs.append(((xe[j], xe[j + 1]), (ye[i], ye[i])))
            if m[i + 1, j] != m[i + 1, j + 1] and 0 <= i < mask.shape[0]:  # vertical edge
                segs.append(((xe[j], xe[j]), (ye[i], ye[i + 1])))
    return segs


def capture_region(lateral, angular, stabilised: dict, region, path,
                   title: str = "Zero-step capture region (Fig. 5-12)",
                   labels=("lateral velocity (m/s)", "angular velocity (rad/s)")):
    """One panel per controller in ``stabilised`` (name -> bool ``[len(lateral), len(angular)]``,
    True = stabilised), each with the boundary of ``region`` (same shape) over it; lateral
    velocity along x, angular along y (as the cost grids)."""
    lateral, angular = np.asarray(lateral, float), np.asarray(angular, float)
    region = np.asarray(region, dtype=bool)
    shape = (lateral.size, angular.size)
    if region.shape != shape:
        raise InputError(f"capture region has shape {region.shape}, the grid {shape}")
    if not stabilised:
        raise InputError("capture figure: give at least one controller's grid")
    for name, g in stabilised.items():
        if np.shape(g) != shape:
            raise InputError(f"grid of {name!r} has shape {np.shape(g)}, expected {shape}")
    path = Path(path)
    xe, ye = _edges(lateral), _edges(angular)
    segs = _boundary(region.T, ye, xe)
    fig, axes = plt.subplots(1, len(stabilised), figsize=(4.2 * len(stabilised), 4), squeeze=False)
    cmap = ListedColormap(["#d9d9d9", "#2c5aa0"])
    for ax, (name, g) in zip(axes[0], stabilised.items()):
        g = np.asarray(g, dtype=bool)
        ax.pcolormesh(xe, ye, g.T.astype(float), cmap=cmap, vmin=0, vmax=1)
        for xs, ys in segs:
            ax.plot(xs, ys, color="#f2c500", lw=2.5)
        ax.set(title=f"{name}: {int(g.sum())} / {g.size} stabilised",
               xlabel=labels[0], ylabel=labels[1])
    handles = [Patch(color="#2c5aa0", label="stabilised"), Patch(color="#d9d9d9", label="not"),
               plt.Line2D([], [], color="#f2c500", lw=2.5,
                          label=f"ICP between the feet ({region.mean():.0%} of the grid)")]
    fig.legend(handles=handles, loc="lower center", ncol=3, frameon=False)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
