"""Footstep plan figures like thesis Fig. 2-2 / 2-5: regions, steps with their orientation, the
goal, and each step's approximate reachable set (eqs. 2.5-2.6)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from contactmip.footsteps.plan import Plan  # noqa: E402
from contactmip.footsteps.problem import Region  # noqa: E402
from contactmip.footsteps.trig import disc_intersection_boundary, approx_cos_sin  # noqa: E402

COLOURS = {"right": (0.2, 0.8, 0.2), "left": (1.0, 0.8, 0.0)}


def region_outline(region: Region) -> np.ndarray:
    """xy outline of a region (its (x, y, yaw) polytope projected, yaw within its bounds)."""
    from contactmip.footsteps.problem import polygon_vertices

    if np.abs(region.A[:, 2]).max() < 1e-12:
        V = polygon_vertices(region.A[:, :2], region.b)
    else:
        from contactmip.geometry.polytope import Polytope

        ylo, yhi = region.bounds[2]
        ylo, yhi = (max(ylo, -np.pi), min(yhi, np.pi))
        cap = np.array([[0, 0, 1.0], [0, 0, -1.0]])
        V = Polytope(np.vstack([region.A, cap]), np.concatenate([region.b, [yhi, -ylo]])).vertices[:, :2]
    hull = ConvexHull(V)
    return V[hull.vertices]


def reachable_outline(robot, pose, foot: str) -> np.ndarray | None:
    """Boundary of the approximate reachable set of the next step from a ``foot`` stance."""
    c, s = approx_cos_sin(float(pose[3]))[0]
    R = np.array([[c, -s], [s, c]])
    centres = robot.stance_circles(foot) @ R.T + pose[:2]
    B = disc_intersection_boundary(centres, np.asarray(robot.radii, float), 240)
    if B.shape[0] < 3:
        return None
    mid = B.mean(axis=0)
    return B[np.argsort(np.arctan2(B[:, 1] - mid[1], B[:, 0] - mid[0]))]


def plot_plan(plan: Plan, path, reachable: bool = True, title: str | None = None) -> None:
    """Save a Fig. 2-2-style figure of ``plan`` to ``path`` (PNG)."""
    pb = plan.problem
    fig, ax = plt.subplots(figsize=(7, 7))
    for i, region in enumerate(pb.regions):
        V = region_outline(region)
        shade = 0.2 + 0.5 * min(1.0, max(0.0, float(region.point[2])))
        ax.fill(V[:, 0], V[:, 1], color="k", alpha=shade * 0.5, lw=0)
        ax.plot(*np.vstack([V, V[:1]]).T, color="0.4", lw=0.8)
        ax.text(*V.mean(axis=0), str(i), color="0.3", fontsize=7, ha="center")
    P = plan.poses
    if reachable:
        for step in plan.steps[1:-1]:
            B = reachable_outline(pb.robot, step.pose, step.foot)
            if B is not None:
                ax.fill(B[:, 0], B[:, 1], color=COLOURS["left" if step.foot == "right" else "right"],
                        alpha=0.08, lw=0)
    ax.plot(P[:, 0], P[:, 1], "k:", lw=0.8)
    for step in plan.steps:
        x, y, _, yaw = step.pose
        ax.plot(x, y, "o", mfc=COLOURS[step.foot], mec="k", ms=9)
        ax.arrow(x, y, 0.15 * np.cos(yaw), 0.15 * np.sin(yaw), color=COLOURS[step.foot],
                 width=0.008, length_includes_head=True)
    g = pb.goal
    ax.plot(g[0], g[1], "o", mfc="none", mec="k", ms=22)
    ax.plot([g[0], g[0] + 0.15 * np.cos(g[3])], [g[1], g[1] + 0.15 * np.sin(g[3])], "k-")
    ax.set_aspect("equal")
    ax.set_title(title or f"{pb.name}: {plan.n_moves} steps, cost {plan.objective:.3g}, "
                          f"gap {plan.gap:.2%}, {plan.time:.2f} s", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
