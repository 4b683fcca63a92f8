"""Interactive 3-D views as self-contained HTML pages (plotly, its JavaScript embedded so a page
opens offline): UAV worlds and trajectories (thesis ch. 3), footstep plans (ch. 2), terrain
regions (2.3, 4.1.1) and animations of the contact models with their contact forces (5.2.1).
Every builder takes the data to draw; nothing here plans, solves or simulates.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from scipy.spatial import ConvexHull

from ..geometry.polytope import Polytope

OBSTACLE = "rgb(200, 60, 40)"
REGION = "rgb(40, 120, 220)"
PATHS = ("rgb(20, 20, 20)", "rgb(230, 140, 0)", "rgb(0, 150, 80)", "rgb(150, 60, 200)")
FEET = {"left": "rgb(240, 200, 0)", "right": "rgb(50, 200, 50)"}
FORCE = "rgb(220, 0, 120)"


def write_page(fig: go.Figure, path, title: str) -> Path:
    """Write ``fig`` as one HTML file with plotly.js inside (no network needed to open it)."""
    path = Path(path)
    fig.update_layout(title=title, margin=dict(l=0, r=0, t=40, b=0), showlegend=True)
    fig.write_html(path, include_plotlyjs=True, full_html=True, auto_play=False,
                   config={"displaylogo": False})
    return path


def hull_mesh(V: np.ndarray, name: str, color: str, opacity: float, legend: bool = True,
              group: str | None = None) -> go.Mesh3d:
    """A 3-D convex body (vertex array (k, 3)) as a triangulated mesh of its hull."""
    V = np.asarray(V, float)
    tri = ConvexHull(V).simplices
    return go.Mesh3d(x=V[:, 0], y=V[:, 1], z=V[:, 2], i=tri[:, 0], j=tri[:, 1], k=tri[:, 2],
                     color=color, opacity=opacity, name=name, showlegend=legend,
                     legendgroup=group or name, flatshading=True, hoverinfo="name")


def polygon_mesh(P: np.ndarray, name: str, color: str, opacity: float, legend: bool = True,
                 group: str | None = None) -> go.Mesh3d:
    """A flat convex polygon (vertices (k, 3) in order around it) as a fan of triangles."""
    P = np.asarray(P, float)
    k = np.arange(1, P.shape[0] - 1)
    return go.Mesh3d(x=P[:, 0], y=P[:, 1], z=P[:, 2], i=np.zeros_like(k), j=k, k=k + 1,
                     color=color, opacity=opacity, name=name, showlegend=legend,
                     legendgroup=group or name, hoverinfo="name")


def _prism(V2: np.ndarray, z0: float, z1: float) -> np.ndarray:
    """A 2-D convex polygon's vertices lifted to a prism between heights z0 and z1."""
    return np.vstack([np.column_stack([V2, np.full(len(V2), z)]) for z in (z0, z1)])


def _ordered(V2: np.ndarray) -> np.ndarray:
    return V2[ConvexHull(V2).vertices]


def _lift(X: np.ndarray, z: float = 0.0) -> np.ndarray:
    return X if X.shape[1] == 3 else np.column_stack([X, np.full(len(X), z)])


def _box(X: np.ndarray, min_height: float) -> dict:
    """Scene axes fitted to the points X (k, 3), true to scale, the vertical extent at least
    ``min_height`` (a flat scene would otherwise be stretched), seen orthographically."""
    lo, hi = X.min(0), X.max(0)
    mid, half = (lo[2] + hi[2]) / 2, max(hi[2] - lo[2], min_height) / 2
    lo[2], hi[2] = mid - half, mid + half
    span = hi - lo
    return dict(aspectmode="manual", aspectratio=dict(zip("xyz", span / span.max())),
                camera=dict(eye=dict(x=-0.6, y=-1.0, z=1.2), projection=dict(type="orthographic")),
                **{f"{a}axis": dict(range=[lo[k], hi[k]]) for k, a in enumerate("xyz")})


def uav_page(path, obstacles, regions: list[Polytope], trajectories, lower, upper, start, goal,
             title: str) -> Path:
    """Obstacles (vertex arrays) and safe regions as meshes, each trajectory (label, sampled
    positions (T, n)) as a line, start and goal as markers; a 2-D world is drawn in the plane
    z = 0 with its obstacles as low prisms."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    flat = lower.size == 2
    h = 0.05 * float(np.max(upper - lower))
    traces = []
    for i, V in enumerate(obstacles):
        body = _prism(np.asarray(V, float), 0.0, h) if flat else V
        traces.append(hull_mesh(body, "obstacles", OBSTACLE, 0.9, i == 0))
    for r, P in enumerate(regions):
        mesh = polygon_mesh(_lift(_ordered(P.vertices)), "regions", REGION, 0.25, r == 0) if flat \
            else hull_mesh(P.vertices, "regions", REGION, 0.08, r == 0)
        traces.append(mesh)
    for (label, X), colour in zip(trajectories, PATHS * len(trajectories)):
        X = _lift(np.asarray(X, float), 0.5 * h)
        traces.append(go.Scatter3d(x=X[:, 0], y=X[:, 1], z=X[:, 2], mode="lines", name=label,
                                   line=dict(color=colour, width=6)))
    ends = _lift(np.vstack([start, goal]).astype(float), 0.5 * h)
    traces.append(go.Scatter3d(x=ends[:, 0], y=ends[:, 1], z=ends[:, 2], mode="markers+text",
                               text=["start", "goal"], name="start, goal",
                               marker=dict(size=6, color="black")))
    fig = go.Figure(traces)
    lo, hi = _lift(lower[None])[0], _lift(upper[None], h)[0]
    fig.update_layout(scene=dict(aspectmode="data", **{f"{a}axis": dict(range=[lo[k], hi[k]])
                                                       for k, a in enumerate("xyz")}))
    return write_page(fig, path, title)


def footsteps_page(path, regions, poses: np.ndarray, feet: list[str], goal: np.ndarray,
                   foot_outlines, title: str) -> Path:
    """Regions (polygons (k, 3) on their planes), the steps (poses (N, 4): x, y, z, yaw; their
    feet "left"/"right", each drawn as its sole outline (k, 3)), the path through them and the
    goal pose."""
    traces = [polygon_mesh(P, "regions", REGION, 0.45, i == 0) for i, P in enumerate(regions)]
    for side in ("left", "right"):
        shown = False
        for f, S in zip(feet, foot_outlines):
            if f == side:
                traces.append(polygon_mesh(S, f"{side} foot", FEET[side], 1.0, not shown))
                shown = True
    P = np.asarray(poses, float)
    traces.append(go.Scatter3d(x=P[:, 0], y=P[:, 1], z=P[:, 2] + 0.01, mode="lines+markers",
                               name="steps", line=dict(color="black", width=3, dash="dot"),
                               marker=dict(size=3, color=[FEET[f] for f in feet]),
                               text=[f"step {k}: {f}" for k, f in enumerate(feet)]))
    g = np.asarray(goal, float)
    traces.append(go.Scatter3d(x=[g[0], g[0] + 0.15 * np.cos(g[3])],
                               y=[g[1], g[1] + 0.15 * np.sin(g[3])], z=[g[2], g[2]],
                               mode="lines+markers", name="goal", marker=dict(size=[8, 2]),
                               line=dict(color="black", width=6)))
    fig = go.Figure(traces)
    fig.update_layout(scene=_box(np.vstack([np.asarray(R, float) for R in regions] + [P[:, :3]]),
                                 min_height=0.75))
    return write_page(fig, path, title)


def terrain_page(path, xs: np.ndarray, ys: np.ndarray, heights: np.ndarray, regions, seeds,
                 title: str) -> Path:
    """The heightmap (heights[i, j] at (xs[j], ys[i]); NaN left open) as a surface, and the
    safe regions as polygons (k, 3) on their fitted planes, with their seeds."""
    traces = [go.Surface(x=xs, y=ys, z=heights, colorscale="Earth", opacity=0.9, name="heightmap",
                         showscale=False, showlegend=True)]
    lift = 0.01
    for i, P in enumerate(regions):
        P = np.asarray(P, float) + [0.0, 0.0, lift]
        traces.append(polygon_mesh(P, f"region {i + 1}", PATHS[1 + i % 3], 0.8))
    S = np.asarray(seeds, float).reshape(-1, 3)
    traces.append(go.Scatter3d(x=S[:, 0], y=S[:, 1], z=S[:, 2] + 2 * lift, mode="markers",
                               name="seeds", marker=dict(size=3, color="black")))
    fig = go.Figure(traces)
    fig.update_layout(scene=dict(aspectmode="data"))
    return write_page(fig, path, title)


def _segments(pairs: np.ndarray) -> tuple[list, list]:
    """(u, v) of segments (S, 2, 2), separated by gaps, for one line trace."""
    u, v = [], []
    for a, b in pairs:
        u += [a[0], b[0], None]
        v += [a[1], b[1], None]
    return u, v


def contact_page(path, times: np.ndarray, links: np.ndarray, points: np.ndarray,
                 forces: np.ndarray, surfaces, axis_names: tuple[str, str], title: str) -> Path:
    """An animation of a planar mechanism drawn in the vertical plane of its motion: per frame
    ``links`` (F, S, 2, 2) segments, contact ``points`` (F, P, 2) and the contact ``forces``
    (F, P, 2) in newtons as arrows from the points (scaled so the largest is a fifth of the
    scene); ``surfaces`` (name, point, tangent) as planes. A slider and a play button step the
    frames; drag to turn the view."""
    links, points, forces = (np.asarray(a, float) for a in (links, points, forces))
    every = np.concatenate([links.reshape(-1, 2), points.reshape(-1, 2)])
    lo, hi = every.min(0), every.max(0)
    size = float(max(hi - lo)) or 1.0
    peak = float(np.linalg.norm(forces, axis=2).max(initial=0.0))
    scale = 0.2 * size / peak if peak > 0 else 0.0
    depth = 0.1 * size

    def frame_traces(k):
        u, v = _segments(links[k])
        tips = points[k] + scale * forces[k]
        pressed = np.linalg.norm(forces[k], axis=1) > 1e-9
        fu, fv = _segments(np.stack([points[k], tips], axis=1)[pressed])
        return [go.Scatter3d(x=u, y=[0.0] * len(u), z=v, mode="lines+markers", name="links",
                             line=dict(color=PATHS[0], width=8), marker=dict(size=3)),
                go.Scatter3d(x=points[k][:, 0], y=np.zeros(len(points[k])), z=points[k][:, 1],
                             mode="markers", name="contact points",
                             marker=dict(size=5, color=np.where(pressed, FORCE, "black").tolist())),
                go.Scatter3d(x=fu, y=[0.0] * len(fu), z=fv, mode="lines", name="contact forces",
                             line=dict(color=FORCE, width=6)),
                go.Cone(x=tips[:, 0], y=np.zeros(len(tips)), z=tips[:, 1],
                        u=scale * forces[k][:, 0] * pressed, v=np.zeros(len(tips)),
                        w=scale * forces[k][:, 1] * pressed, sizemode="absolute",
                        sizeref=0.04 * size, anchor="tip", showscale=False, name="force heads",
                        colorscale=[[0, FORCE], [1, FORCE]], hoverinfo="skip")]

    statics = []
    for name, p, t in surfaces:
        a, b = np.asarray(p, float) - 2 * size * np.asarray(t), np.asarray(p, float) + 2 * size * np.asarray(t)
        quad = np.array([[a[0], -depth, a[1]], [b[0], -depth, b[1]], [b[0], depth, b[1]],
                         [a[0], depth, a[1]]])
        statics.append(polygon_mesh(quad, name, "rgb(150, 150, 150)", 0.5))
    moving = frame_traces(0)
    ids = list(range(len(statics), len(statics) + len(moving)))
    frames = [go.Frame(data=frame_traces(k), traces=ids, name=f"{t:.2f}")
              for k, t in enumerate(times)]
    fig = go.Figure(statics + moving, frames=frames)
    pad = 0.3 * size
    rng = dict(x=[lo[0] - pad, hi[0] + pad], z=[lo[1] - pad, hi[1] + pad])
    step = dict(frame=dict(duration=40, redraw=True), mode="immediate", transition=dict(duration=0))
    fig.update_layout(
        scene=dict(xaxis=dict(title=f"{axis_names[0]} [m]", range=rng["x"]),
                   yaxis=dict(title="", range=[-2 * depth, 2 * depth], showticklabels=False),
                   zaxis=dict(title=f"{axis_names[1]} [m]", range=rng["z"]),
                   aspectmode="manual",
                   aspectratio=dict(x=1.0, y=4 * depth / (rng["x"][1] - rng["x"][0]),
                                    z=(rng["z"][1] - rng["z"][0]) / (rng["x"][1] - rng["x"][0])),
                   camera=dict(eye=dict(x=0.2, y=-1.4, z=0.3))),
        updatemenus=[dict(type="buttons", x=0.05, y=0.05, xanchor="left", buttons=[
            dict(label="play", method="animate", args=[None, dict(step, fromcurrent=True)]),
            dict(label="pause", method="animate",
                 args=[[None], dict(step, frame=dict(duration=0, redraw=False))])])],
        sliders=[dict(x=0.15, y=0.05, len=0.8, currentvalue=dict(prefix="t = ", suffix=" s"),
                      steps=[dict(label=f.name, method="animate",
                                  args=[[f.name], dict(step, frame=dict(duration=0, redraw=True))])
                             for f in frames])])
    return write_page(fig, path, title)
