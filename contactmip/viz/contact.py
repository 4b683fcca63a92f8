"""Figures of contact simulations: a plot of states, contact forces and modes, and an animation
(a GIF written by Pillow, matplotlib's own image library) of the mechanism against its
surfaces."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402


def plot_trajectory(model, traj, path) -> Path:
    """States (positions, velocities), normal contact forces [N] and the contact mode of every
    complementarity pair (1: gap closed / force free) over time; saves a PNG."""
    path = Path(path)
    t, n = traj.t, model.n
    fig, ax = plt.subplots(4, 1, figsize=(9, 11), sharex=True,
                           gridspec_kw={"height_ratios": [2, 2, 2, 3]})
    names = model.robot.joint_names
    for i in range(n):
        ax[0].plot(t, traj.x[:, i], label=names[i])
        ax[1].plot(t, traj.x[:, n + i], label=names[i])
    ax[0].set_ylabel("position [m, rad]")
    ax[1].set_ylabel("velocity [m/s, rad/s]")
    ax[0].legend(fontsize=7, ncol=3)
    fn = traj.normal_forces()
    for k, c in enumerate(model.contacts):
        ax[2].step(t[1:], fn[:, k], where="pre", label=c.name)
    ax[2].set_ylabel("normal force [N]")
    ax[2].legend(fontsize=7)
    ax[3].imshow(traj.z.T, aspect="auto", interpolation="nearest", cmap="Greys",
                 extent=(t[0], t[-1], traj.z.shape[1] - 0.5, -0.5))
    ax[3].set_yticks(range(len(traj.pair_names)), traj.pair_names, fontsize=6)
    ax[3].set_ylabel("mode (black: gap closed)")
    ax[3].set_xlabel("time [s]")
    fig.suptitle(f"{model.name}: {'re-linearised' if traj.relinearized else 'fixed'} LCP plant, "
                 f"dt = {traj.dt:g} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _limits(model, traj):
    pts = np.concatenate([model.robot.skeleton(x[: model.n]).reshape(-1, 2) for x in traj.x[::5]])
    lo, hi = pts.min(0), pts.max(0)
    for c in model.contacts:
        lo, hi = np.minimum(lo, c.surface.point), np.maximum(hi, c.surface.point)
    pad = 0.15 * max(hi - lo)
    return lo - pad, hi + pad


def _bodies(robot, q) -> list[np.ndarray]:
    """Polygons (k, 2) of the bodies carrying three or more joints (the humanoid's torso: its
    shoulders and hips), through the origins of those joints in angular order."""
    robot.skeleton(q)  # forward kinematics into robot.data
    m, d = robot.model, robot.data
    out = []
    for i in range(1, m.njoints):
        kids = [j for j in range(1, m.njoints) if m.parents[j] == i]
        if len(kids) >= 3:
            p = np.array([d.oMi[j].translation[robot.axes] for j in kids])
            c = p.mean(0)
            out.append(p[np.argsort(np.arctan2(*(p - c).T[::-1]))])
    return out


def animate(model, traj, path, fps: int = 25, title: str | None = None) -> Path:
    """GIF of the mechanism (links as segments, bodies carrying three or more joints as
    polygons, contact points as dots; red when pressed) and the surfaces, at ``fps`` frames per
    second of simulated time, under ``title``. The still parts are drawn once; each frame
    redraws only the moving ones over them (blitting)."""
    path = Path(path)
    lo, hi = _limits(model, traj)
    fig, ax = plt.subplots(figsize=(6, 6 * min(2.0, max(0.5, (hi[1] - lo[1]) / (hi[0] - lo[0])))))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax_names = "xyz"
    ax.set_xlabel(f"{ax_names[model.robot.axes[0]]} [m]")
    ax.set_ylabel(f"{ax_names[model.robot.axes[1]]} [m]")
    for s in {c.surface.name: c.surface for c in model.contacts}.values():
        d = 10 * s.tangent
        a, b = s.point - d, s.point + d
        ax.plot([a[0], b[0]], [a[1], b[1]], color="0.3", lw=3)
        ax.fill([a[0], b[0], b[0] - 0.1 * s.normal[0], a[0] - 0.1 * s.normal[0]],
                [a[1], b[1], b[1] - 0.1 * s.normal[1], a[1] - 0.1 * s.normal[1]], color="0.8")
    links = [ax.plot([], [], "-o", color="C0", lw=3, ms=4, animated=True)[0]
             for _ in range(len(model.robot.skeleton(traj.x[0][: model.n])))]
    bodies = [ax.fill(b[:, 0], b[:, 1], color="C0", alpha=0.35, animated=True)[0]
              for b in _bodies(model.robot, traj.x[0][: model.n])]
    if title:
        ax.set_title(title)
    dots = ax.scatter(np.zeros(len(model.contacts)), np.zeros(len(model.contacts)), s=40, zorder=5,
                      animated=True)
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, animated=True)
    stride = max(1, int(round(1.0 / (fps * traj.dt))))
    frames = np.arange(0, traj.x.shape[0], stride)
    fn = np.vstack([np.zeros((1, len(model.contacts))), traj.normal_forces()])
    names = [c.point for c in model.contacts]

    def draw(k):
        q = traj.x[k][: model.n]
        for line, seg in zip(links, model.robot.skeleton(q)):
            line.set_data(seg[:, 0], seg[:, 1])
        for patch, b in zip(bodies, _bodies(model.robot, q)):
            patch.set_xy(b)
        dots.set_offsets(model.robot.point_positions(q, names))
        dots.set_color(np.where(fn[k] > 1e-6, "red", "k"))
        label.set_text(f"t = {traj.t[k]:.2f} s")
        return [*links, *bodies, dots, label]

    canvas = fig.canvas
    canvas.draw()
    still = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        canvas.restore_region(still)
        for artist in draw(k):
            ax.draw_artist(artist)
        images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())).convert("RGB"))
    plt.close(fig)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0)
    return path
