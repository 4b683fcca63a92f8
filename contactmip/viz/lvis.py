"""Figures of an LVIS run (thesis 5.4.1): Fig. 5-4 intervals and the learned cost along a slice,
Fig. 5-5 gap histogram, Fig. 5-7 accumulated-cost grids (one row per engine), Fig. 5-8 learned vs
LQR cost-to-go, the training curve, and the Fig. 5-6 recovery as a GIF
(``contactmip.viz.contact.animate``), all from the data of :mod:`contactmip.lvis.figure_data`."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

from contactmip.lvis.figure_data import CostToGoPlane, EvalFigures, IntervalSlice  # noqa: E402

from .contact import animate  # noqa: E402


def intervals_slice(data: IntervalSlice, path):
    """Fig. 5-4: each sample's [J_lb, J_ub] as a connected pair over ``x0[axis]`` (other states 0),
    with the learned cost and the LQR cost-to-go along the same line."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for x, lo, hi in zip(data.x, data.lower, data.upper):
        ax.plot([x, x], [lo, hi], "-o", color="0.35", ms=3, lw=1)
    ax.plot(data.line, data.learned, color="C2", lw=2, label="learned cost-to-go")
    ax.plot(data.line, data.lqr, color="C3", lw=1.5, label="LQR cost-to-go")
    ax.plot([], [], "-o", color="0.35", ms=3, label="sample [J_lb, J_ub]")
    ax.set(xlabel=data.label, ylabel="cost-to-go", title="Interval samples and the learned cost (Fig. 5-4)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def gap_histogram(samples, path, time_limit: float):
    """Fig. 5-5: optimality gap (J_ub - J_lb) / J_ub of every usable sample, log counts."""
    path = Path(path)
    g = np.clip([s.gap for s in samples if s.usable], 0, 1)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(g, bins=40, range=(0, 1), color="C0")
    ax.set_yscale("log")
    backends = ", ".join(sorted({s.backend for s in samples}))
    ax.set(xlabel=f"mixed-integer optimality gap after {time_limit:g} s",
           ylabel="number of optimisations",
           title=f"Cart-pole, {len(g)} samples ({backends}); "
                 f"{np.mean(g <= 0.01) * 100:.1f} % within 1 %")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


ENGINE_LABELS = {"lcp": "LCP simulator", "mujoco": "MuJoCo"}


def cost_grids(grids: dict, grid: int, path):
    """Fig. 5-7 (and 5-11): accumulated cost of each controller (columns) over the (cart, pole)
    velocity grid on each engine (rows, side by side), one shared logarithmic colour scale;
    stabilised runs marked with a dot."""
    path = Path(path)
    engines = list(grids)
    names = list(grids[engines[0]])
    C = {(e, c): np.array([r["cost"] for r in grids[e][c]]).reshape(grid, grid)
         for e in engines for c in names}
    lo = max(1e-1, min(float(v[v > 0].min(initial=np.inf)) for v in C.values()))
    hi = max(float(v.max()) for v in C.values())
    C = {k: np.clip(v, lo, hi) for k, v in C.items()}  # a zero cost (x0 at rest) at the floor
    fig, axs = plt.subplots(len(engines), len(names),
                            figsize=(4.4 * len(names), 4.2 * len(engines)), squeeze=False,
                            constrained_layout=True)
    xd, td = np.linspace(-8, 8, grid), np.linspace(-np.pi, np.pi, grid)
    gx, gt = np.meshgrid(xd, td, indexing="ij")
    for row, e in zip(axs, engines):
        for ax, c in zip(row, names):
            im = ax.imshow(C[e, c].T, origin="lower", extent=(xd[0], xd[-1], td[0], td[-1]),
                           aspect="auto", norm=LogNorm(lo, hi), cmap="viridis")
            st = np.array([r["stabilised"] for r in grids[e][c]]).reshape(grid, grid)
            ax.plot(gx[st], gt[st], "w.", ms=3)
            ax.set(title=f"{c}, {ENGINE_LABELS.get(e, e)}: {int(st.sum())}/{grid * grid} "
                         f"stabilised",
                   xlabel="initial cart velocity [m/s]", ylabel="initial pole velocity [rad/s]")
    fig.colorbar(im, ax=axs.ravel().tolist(), label="accumulated cost")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def cost_to_go_slice(data: CostToGoPlane, path):
    """Fig. 5-8: learned cost-to-go and the LQR cost-to-go on the q1 = q2 = 0 slice, one shared
    logarithmic colour scale."""
    path = Path(path)
    xd, td, J, S = data.cart_velocity, data.pole_velocity, data.learned, data.lqr
    hi = max(J.max(), S.max())
    norm = LogNorm(max(1.0, min(J.min(), S.min())), hi)  # one log scale: both shapes visible
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    for ax, M, t in zip(axs, (J, S), ("(a) learned cost-to-go", "(b) LQR cost-to-go")):
        im = ax.imshow(np.clip(M, norm.vmin, hi).T, origin="lower", aspect="auto", norm=norm,
                       extent=(xd[0], xd[-1], td[0], td[-1]), cmap="viridis")
        ax.set(title=t, xlabel="cart velocity [m/s]", ylabel="pole velocity [rad/s]")
    fig.colorbar(im, ax=axs.tolist(), label="cost-to-go")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def training_curve(events, path):
    """Training and validation loss of each net per epoch across the DAgger iterations, and the
    dataset size."""
    path = Path(path)
    tr = [e for e in events if e.get("event") == "train"]
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for name in (tr[0]["losses"] if tr else {}):
        curve = np.array([c for e in tr for c in e["losses"][name]["curve"]], float)
        ep = np.arange(len(curve))
        axs[0].plot(ep, curve[:, 0], label=f"{name} train")
        axs[0].plot(ep, curve[:, 1], "--", label=f"{name} validation")
    axs[0].set(yscale="log", xlabel="epoch (all iterations)", ylabel="loss",
               title="Training curve (cost: interval hinge, policy: MSE)")
    axs[0].legend(fontsize=8)
    axs[1].plot([e["iteration"] for e in tr], [e["samples"] for e in tr], "o-")
    axs[1].set(xlabel="DAgger iteration", ylabel="samples trained on", title="Dataset size")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def all_figures(figs: EvalFigures, out) -> dict:
    """Every figure of an evaluation into ``out``; returns {figure: file}."""
    out = Path(out)
    paths = {}
    if figs.slice is not None:
        paths["fig5_4"] = str(intervals_slice(figs.slice, out / "fig5_4_intervals.png"))
    paths["fig5_5"] = str(gap_histogram(figs.samples, out / "fig5_5_gaps.png", figs.time_limit))
    paths["fig5_7"] = str(cost_grids(figs.grids, figs.grid, out / "fig5_7_cost_grids.png"))
    paths["fig5_8"] = str(cost_to_go_slice(figs.cost_to_go, out / "fig5_8_cost_to_go.png"))
    paths["training"] = str(training_curve(figs.events, out / "training_curve.png"))
    paths["fig5_6"] = str(animate(figs.model, figs.recovery, out / "fig5_6_recovery.gif"))
    return paths
