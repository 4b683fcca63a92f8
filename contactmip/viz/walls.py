"""Figures of a run evaluated across an environment parameter (thesis 5.5): Fig. 5-14 (the
learned cost-to-go over cart velocity and wall distance with the LQR cost, fresh interval
samples and the cut-off lines), the stabilised counts per value, and the accumulated-cost grids
per value (Fig. 5-7 rows), from the data of :mod:`contactmip.lvis.cutoff` and
:mod:`contactmip.lvis.parametric`."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402
from scipy.interpolate import RegularGridInterpolator  # noqa: E402

from contactmip.lvis.cutoff import WallFigure  # noqa: E402
from contactmip.lvis.evaluate import grid_axes  # noqa: E402

from .lvis import cost_grids  # noqa: E402


def wall_cost(fig_data: WallFigure, path):
    """Fig. 5-14: (a) the learned cost-to-go (blue mesh) over cart velocity and distance, the
    LQR cost-to-go (red), fresh samples' [J_lb, J_ub] (black) and the horizon line
    d = T |v| (yellow); (b) the learned cost's relative departure from LQR with the cut-off
    points, their fitted line and the horizon line."""
    f, path = fig_data, Path(path)
    V, D = np.meshgrid(f.velocity, f.distance, indexing="ij")
    S = np.repeat(f.lqr[:, None], f.distance.size, axis=1)
    fig = plt.figure(figsize=(13, 5.2))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    step = max(1, f.velocity.size // 30), max(1, f.distance.size // 20)
    ax.plot_wireframe(V, D, f.learned, rstride=step[0], cstride=step[1], color="C0", lw=0.6,
                      label="learned cost-to-go")
    ax.plot_wireframe(V, D, S, rstride=step[0], cstride=f.distance.size, color="C3", lw=0.8,
                      label="LQR cost-to-go")
    if f.fixed is not None:
        ax.plot(f.velocity, np.full(f.velocity.size, f.nominal), f.fixed, color="k", lw=2,
                label=f"fixed-wall net ({f.nominal:g} m, 5.4.1)")
    s = f.samples
    for v, d, lo, hi in zip(s["v"], s["d"], s["lower"], s["upper"]):
        ax.plot([v, v], [d, d], [lo, hi], "-o", color="C2", lw=1.2, ms=2)
    ax.plot([], [], "-o", color="C2", ms=2,
            label=f"fresh samples [J_lb, J_ub] (seed {s['seed']})")
    T = f.cut.horizon
    on = RegularGridInterpolator((f.velocity, f.distance), f.learned)
    for sign in (-1, 1):  # the horizon line, drawn on the learned surface
        d = np.linspace(f.distance[0], f.distance[-1], 60)
        v = sign * d / T
        keep = np.abs(v) <= np.abs(f.velocity).max()
        ax.plot(v[keep], d[keep], on(np.c_[v[keep], d[keep]]), color="gold", lw=2.5,
                label=f"d = {T:g} |v|" if sign > 0 else None)
    ax.set(xlabel="initial cart velocity [m/s]", ylabel=f"{f.parameter} [m]",
           zlabel="cost-to-go", title="(a) learned cost-to-go (Fig. 5-14)")
    ax.legend(fontsize=7, loc="upper center")
    ax2 = fig.add_subplot(1, 2, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(S > 0, (f.learned - S) / S, np.nan)
    im = ax2.pcolormesh(V, D, np.clip(rel, -1, 1), shading="auto", cmap="RdBu_r",
                        norm=TwoSlopeNorm(0.0, -1.0, 1.0))
    fig.colorbar(im, ax=ax2, label="(learned - LQR) / LQR, clipped to [-1, 1]")
    vv = np.linspace(-np.abs(f.velocity).max(), np.abs(f.velocity).max(), 200)
    ax2.plot(vv, T * np.abs(vv), color="gold", lw=2.5, label=f"thesis: d = {T:g} |v|")
    if np.isfinite(f.cut.slope):
        ax2.plot(vv, f.cut.slope * np.abs(vv), "k--", lw=1.5,
                 label=f"fitted: d = {f.cut.slope:.3f} |v| (margin {f.cut.margin:g})")
        ax2.plot(f.cut.velocity, f.cut.distance, "k.", ms=4, label="cut-off points (at |v|)")
    for b in f.trained:
        ax2.axhline(b, color="0.4", lw=0.8, ls=":")
    ax2.set(xlim=(f.velocity[0], f.velocity[-1]), ylim=(f.distance[0], f.distance[-1]),
            xlabel="initial cart velocity [m/s]", ylabel=f"{f.parameter} [m] (dotted: trained "
                                                         f"range)",
            title="(b) departure from LQR and the cut-off")
    ax2.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def stabilised_by_value(summary: dict, path):
    """Stabilised grid runs of each controller at each value of the parameter, the training
    range shaded."""
    path = Path(path)
    envs = summary["environments"]
    x = [e["value"] for e in envs]
    n = summary["grid"] ** 2
    fig, ax = plt.subplots(figsize=(6.5, 4))
    if summary.get("varied"):
        ax.axvspan(*summary["range"], color="0.9", label="trained range")
    for c in envs[0]["controllers"]:
        ax.plot(x, [e["controllers"][c]["stabilised"] for e in envs], "o-", label=c)
    ax.set(xlabel=summary["parameter"], ylabel=f"stabilised runs of {n}",
           title=f"Grid {summary['grid']} x {summary['grid']} per {summary['parameter']}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def env_figures(report: dict, out, wall: WallFigure | None = None) -> dict:
    """The figures of a parametric evaluation into ``out``; returns {figure: file}."""
    out = Path(out)
    s = report["summary"]
    key = next(k for k in report if k.endswith("_env"))
    paths = {"stabilised": str(stabilised_by_value(s, out / "walls_stabilised.png")),
             "grids": str(cost_grids(report[key], grid_axes(s["model"], s["grid"]),
                                     out / "walls_cost_grids.png"))}
    if wall is not None:
        paths["fig5_14"] = str(wall_cost(wall, out / "fig5_14_wall_cost.png"))
    return paths
