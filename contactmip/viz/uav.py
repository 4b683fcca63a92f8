"""Figures of the UAV planner: 2-D worlds with regions and trajectories (thesis Figs. 3-4, 3-5,
3-7), 3-D views (Figs. 3-1, 3-8), the flatness states (3.2.5) and the Fig. 3-6 benchmark bars."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def _polygon(V):
    return V[ConvexHull(V).vertices]


def plot_2d(path, obstacles, regions, trajectories, lower, upper, start=None, goal=None,
            title: str = "") -> Path:
    """Obstacles (grey), regions (translucent), and each (label, PiecewisePolynomial) with its
    piece breaks marked."""
    fig, ax = plt.subplots(figsize=(6, 6))
    for i, R in enumerate(regions):
        V = _polygon(R.vertices)
        ax.fill(V[:, 0], V[:, 1], color=COLOURS[i % len(COLOURS)], alpha=0.15, lw=1)
    for V in obstacles:
        P = _polygon(np.asarray(V))
        ax.fill(P[:, 0], P[:, 1], color="0.35")
    for k, (label, traj) in enumerate(trajectories):
        _, X = traj.sample(60)
        ax.plot(X[:, 0], X[:, 1], lw=2, label=label, color=f"C{k}")
        B = traj(traj.breaks)
        ax.plot(B[:, 0], B[:, 1], "o", ms=4, color=f"C{k}")
    for p, mk in ((start, "^"), (goal, "*")):
        if p is not None:
            ax.plot(p[0], p[1], mk, ms=12, color="k")
    ax.set_xlim(lower[0], upper[0])
    ax.set_ylim(lower[1], upper[1])
    ax.set_aspect("equal")
    if trajectories:
        ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def _faces3d(V):
    hull = ConvexHull(V)
    return [V[s] for s in hull.simplices]


def plot_3d(path, obstacles, regions, trajectories, lower, upper, title: str = "") -> Path:
    """3-D view: obstacles (grey), regions (translucent), trajectories."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for i, R in enumerate(regions):
        ax.add_collection3d(Poly3DCollection(_faces3d(R.vertices), alpha=0.06,
                                             facecolor=COLOURS[i % len(COLOURS)]))
    for V in obstacles:
        ax.add_collection3d(Poly3DCollection(_faces3d(np.asarray(V)), alpha=0.7,
                                             facecolor="0.4", edgecolor="0.2", lw=0.2))
    for k, (label, traj) in enumerate(trajectories):
        _, X = traj.sample(60)
        ax.plot(X[:, 0], X[:, 1], X[:, 2], lw=2, label=label, color=f"C{k}")
    ax.set_xlim(lower[0], upper[0])
    ax.set_ylim(lower[1], upper[1])
    ax.set_zlim(lower[2], upper[2])
    ax.set_box_aspect(np.asarray(upper) - np.asarray(lower))
    if trajectories:
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def plot_flatness(path, states) -> Path:
    """Thrust, roll/pitch, body rates and angular accelerations of each (label, FlatState)."""
    fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    for k, (label, s) in enumerate(states):
        axes[0].plot(s.time, s.thrust, color=f"C{k}", label=label)
        for i, ls in zip(range(2), ("-", "--")):
            axes[1].plot(s.time, np.degrees(s.euler[:, i]), ls, color=f"C{k}")
        for i, ls in zip(range(3), ("-", "--", ":")):
            axes[2].plot(s.time, s.body_rates[:, i], ls, color=f"C{k}")
            axes[3].plot(s.time, s.angular_acceleration[:, i], ls, color=f"C{k}")
    for ax, lab in zip(axes, ("thrust (N)", "roll -, pitch -- (deg)", "p -, q --, r : (rad/s)",
                              "angular acc. (rad/s^2)")):
        ax.set_ylabel(lab, fontsize=8)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def plot_benchmark(path, rows: list[dict]) -> Path:
    """Fig. 3-6: per setting and obstacle count, mean/std solve time, fraction solved, cost."""
    settings = sorted({r["setting"] for r in rows}, key=lambda s: (s.startswith("faces"), s))
    counts = sorted({r["obstacles"] for r in rows})
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    width = 0.8 / max(1, len(settings))
    for k, s in enumerate(settings):
        x = np.arange(len(counts)) + (k - (len(settings) - 1) / 2) * width
        sel = [[r for r in rows if r["setting"] == s and r["obstacles"] == c] for c in counts]
        times = [[r["time"] for r in g if r["solved"]] for g in sel]
        costs = [[r["objective"] for r in g if r["solved"]] for g in sel]
        axes[0].bar(x, [np.mean(t) if t else 0 for t in times], width,
                    yerr=[np.std(t) if t else 0 for t in times], label=s, color=f"C{k}")
        axes[1].bar(x, [np.mean([r["solved"] for r in g]) if g else 0 for g in sel], width,
                    color=f"C{k}")
        axes[2].bar(x, [np.mean(c) if c else 0 for c in costs], width,
                    yerr=[np.std(c) if c else 0 for c in costs], color=f"C{k}")
    axes[0].set_yscale("log")            # the formulations differ by orders of magnitude
    axes[0].set_ylabel("solver time (s)")
    axes[1].set_ylabel("fraction solved")
    axes[2].set_ylabel("optimal cost")
    axes[2].set_xticks(np.arange(len(counts)), [str(c) for c in counts])
    axes[2].set_xlabel("number of obstacles")
    axes[0].legend(fontsize=8)
    return _save(fig, path)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
