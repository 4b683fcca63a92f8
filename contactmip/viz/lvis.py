"""Figures of an evaluation (thesis 5.4.1, 5.4.2): accumulated-cost grids of every controller, one
row per engine (Figs. 5-7, 5-11, 5-13), the zero-step capture region over the complete grids
(Fig. 5-12, :mod:`contactmip.viz.capture`), the animated run as a GIF (Figs. 5-6, 5-10,
``contactmip.viz.contact.animate``) and, for a trained run, Fig. 5-4 intervals and the learned
cost along a slice, Fig. 5-5 gap histogram, Fig. 5-8 learned vs LQR cost-to-go and the training
curve, all from the data of :mod:`contactmip.lvis.figure_data`."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

from contactmip.lvis.figure_data import (ENGINE_LABELS, CostToGoPlane, EvalFigures,  # noqa: E402
                                         GridAxes, IntervalSlice)

from .capture import capture_region  # noqa: E402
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


def gap_histogram(samples, path, time_limit: float, model: str = "cartpole"):
    """Fig. 5-5: optimality gap (J_ub - J_lb) / J_ub of every usable sample, log counts."""
    path = Path(path)
    g = np.clip([s.gap for s in samples if s.usable], 0, 1)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(g, bins=40, range=(0, 1), color="C0")
    ax.set_yscale("log")
    backends = ", ".join(sorted({s.backend for s in samples}))
    ax.set(xlabel=f"mixed-integer optimality gap after {time_limit:g} s",
           ylabel="number of optimisations",
           title=f"{model}, {len(g)} samples ({backends}); "
                 f"{np.mean(g <= 0.01) * 100:.1f} % within 1 %")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def cost_grids(grids: dict, axes: GridAxes, path):
    """Accumulated cost of each controller (columns) over the grid on each engine (rows, side by
    side), one shared logarithmic colour scale; stabilised runs marked with a dot, cells not run
    left blank (Figs. 5-7, 5-11, 5-13)."""
    path = Path(path)
    engines = list(grids)
    names = list(grids[engines[0]])
    C = {(e, c): axes.array(grids[e][c], "cost") for e in engines for c in names}
    made = [v[np.isfinite(v)] for v in C.values()]
    lo = max(1e-1, min(float(v[v > 0].min(initial=np.inf)) for v in made))
    hi = max(lo * 10, max(float(v.max(initial=0.0)) for v in made))
    C = {k: np.clip(v, lo, hi) for k, v in C.items()}  # a zero cost (x0 at rest) at the floor
    fig, axs = plt.subplots(len(engines), len(names),
                            figsize=(4.4 * len(names), 4.2 * len(engines)), squeeze=False,
                            constrained_layout=True)
    a, b = axes.values
    ga, gb = np.meshgrid(a, b, indexing="ij")
    span = (a[0], a[-1], b[0], b[-1]) if a.size > 1 and b.size > 1 else None
    cmap = plt.get_cmap("viridis").with_extremes(bad="white")
    for row, e in zip(axs, engines):
        for ax, c in zip(row, names):
            im = ax.imshow(np.ma.masked_invalid(C[e, c]).T, origin="lower", extent=span,
                           aspect="auto", norm=LogNorm(lo, hi), cmap=cmap)
            st = axes.array(grids[e][c], "stabilised") == 1
            if span is not None:
                ax.plot(ga[st], gb[st], "w.", ms=3)
            ax.set(title=f"{c}, {ENGINE_LABELS.get(e, e)}: {int(st.sum())}/"
                         f"{len(grids[e][c])} stabilised",
                   xlabel=axes.labels[0], ylabel=axes.labels[1])
    fig.colorbar(im, ax=axs.ravel().tolist(), label="accumulated cost")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def cost_to_go_slice(data: CostToGoPlane, path):
    """Fig. 5-8: learned cost-to-go and the LQR cost-to-go on the q1 = q2 = 0 slice, one shared
    logarithmic colour scale."""
    path = Path(path)
    xd, td, J, S = data.first, data.second, data.learned, data.lqr
    hi = max(J.max(), S.max())
    norm = LogNorm(max(1.0, min(J.min(), S.min())), hi)  # one log scale: both shapes visible
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    for ax, M, t in zip(axs, (J, S), ("(a) learned cost-to-go", "(b) LQR cost-to-go")):
        im = ax.imshow(np.clip(M, norm.vmin, hi).T, origin="lower", aspect="auto", norm=norm,
                       extent=(xd[0], xd[-1], td[0], td[-1]), cmap="viridis")
        ax.set(title=t, xlabel=data.labels[0].replace("initial ", ""),
               ylabel=data.labels[1].replace("initial ", ""))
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


CARTPOLE_NUMBERS = {"grids": "5_7", "recovery": "5_6"}
HUMANOID_NUMBERS = {"grids": "5_11", "recovery": "5_10", "capture": "5_12"}  # a model with feet


def all_figures(figs: EvalFigures, out) -> dict:
    """Every figure of an evaluation into ``out``, numbered as the thesis numbers the cart-pole's
    or, for a model with feet (a capture region), the humanoid's; returns {figure: file}."""
    out = Path(out)
    num = HUMANOID_NUMBERS if figs.capture is not None else CARTPOLE_NUMBERS
    paths = {}
    if figs.slice is not None:
        paths["fig5_4"] = str(intervals_slice(figs.slice, out / "fig5_4_intervals.png"))
    if figs.samples is not None:
        paths["fig5_5"] = str(gap_histogram(figs.samples, out / "fig5_5_gaps.png",
                                            figs.time_limit, figs.model.name))
    g = num["grids"]
    paths[f"fig{g}"] = str(cost_grids(figs.grids, figs.axes, out / f"fig{g}_cost_grids.png"))
    if figs.cost_to_go is not None:
        paths["fig5_8"] = str(cost_to_go_slice(figs.cost_to_go, out / "fig5_8_cost_to_go.png"))
    if figs.events is not None:
        paths["training"] = str(training_curve(figs.events, out / "training_curve.png"))
    if figs.capture is not None and figs.capture.stabilised:
        c = figs.capture
        paths["fig5_12"] = str(capture_region(c.lateral, c.angular, c.stabilised, c.region,
                                              out / "fig5_12_capture.png",
                                              labels=figs.axes.labels))
    if figs.recovery is not None:
        r = num["recovery"]
        x0 = figs.recovery.x[0] - figs.model.x_star
        push = ", ".join(f"{n} = {x0[i]:g}" for i, n in enumerate(figs.model.state_names)
                         if x0[i])
        paths[f"fig{r}"] = str(animate(figs.model, figs.recovery, out / f"fig{r}_recovery.gif",
                                       title=f"{figs.recovery_controller} from {push or 'rest'}"))
    return paths
