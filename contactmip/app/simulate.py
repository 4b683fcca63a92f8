"""``contactmip simulate``: run a model in the LCP plant and save a GIF, a plot and the data.

Example: ``contactmip simulate --model cartpole --controller lqr --v0 4 2 --seconds 4 --out out``
(the pole is thrown into the right wall; the LQR catches it after it bounces off).
``--v0`` gives the first velocities of the state (the rest are zero): cart-pole
``[xdot, thetadot]``, humanoid ``[ydot, zdot, thetadot, ...]`` of the floating base first.
"""
from __future__ import annotations

import json

import numpy as np

from contactmip.app import argtypes
from contactmip.errors import InputError

from contactmip.contact import HumanoidConfig, Simulator, humanoid, load_model, lqr
from contactmip.contact.spec import shipped

DEFAULT_V0 = {"cartpole": [4.0, 2.0], "humanoid": [1.0, 0.0, 2.0]}
MAX_STEPS = 100_000  # about 4 min of LCP steps (2-4 ms each)
MAX_FRAMES = 1_000  # GIF frames (about 0.2 s each to draw)


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="simulate a contact model (shipped or from a model file)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default="cartpole", metavar="NAME|FILE",
                   help="a shipped model (" + ", ".join(shipped()) + ") or a model file "
                        "(.toml, docs/model-files.md); default cartpole")
    p.add_argument("--controller", choices=("lqr", "none"), default="lqr",
                   help="lqr: the model's LQR (designed at the model's MPC step); none: zero input")
    p.add_argument("--v0", type=argtypes.finite_float, nargs="*", default=None,
                   help="initial velocities (leading entries; default per model: "
                        + ", ".join(f"{k} {v}" for k, v in DEFAULT_V0.items())
                        + "; zero for other models)")
    p.add_argument("--seconds", type=argtypes.positive_float, default=4.0)
    p.add_argument("--dt", type=argtypes.positive_float, default=0.01,
                   help="simulation step [s] (100 Hz as the thesis's evaluation)")
    p.add_argument("--contacts", choices=("original", "all"), default=None,
                   help="humanoid contact pairs: the original's four (default), or all limbs "
                        "vs floor/wall")
    p.add_argument("--fixed", action="store_true",
                   help="fixed linearisation at the initial state (the optimiser's model)")
    p.add_argument("--fps", type=argtypes.bounded(int, 1, 50), default=25,
                   help="GIF frames per simulated second, 1-50 (GIF delays are whole 10 ms and "
                        "viewers slow down shorter ones)")
    p.add_argument("--out", default="out", help="output directory")
    p.add_argument("--html", metavar="FILE.html", default=None,
                   help="also write an interactive 3-D animation with the contact forces as "
                        "arrows (opens offline in a browser), at --fps")
    p.set_defaults(func=run)


def html_view(model, traj, path, fps: int):
    """Frames every 1 / fps s (as the GIF): links, contact points and each contact's force
    cn n + (beta+ - beta-) t in newtons (the LCS layout of contactmip.contact.lcs): the largest
    of the steps since the previous frame, so an impact shorter than a frame is still drawn."""
    from contactmip.viz.html import contact_page

    col = {name: i for i, name in enumerate(traj.pair_names)}
    W = np.vstack([np.zeros((1, traj.w.shape[1])), traj.w]) * traj.weight   # W[k]: led to x[k]
    F = np.zeros((W.shape[0], len(model.contacts), 2))
    for i, c in enumerate(model.contacts):
        t = W[:, col[f"beta+[{c.name}]"]] - W[:, col[f"beta-[{c.name}]"]] \
            if f"beta+[{c.name}]" in col else 0.0
        F[:, i] = np.outer(W[:, col[f"cn[{c.name}]"]], c.surface.normal) \
            + np.outer(t, c.surface.tangent)
    frames = np.arange(0, traj.x.shape[0], max(1, round(1.0 / (fps * traj.dt))))
    names = [c.point for c in model.contacts]
    links, points, forces = [], [], []
    for j, k in enumerate(frames):
        q = traj.x[k][: model.n]
        links.append(model.robot.skeleton(q))
        points.append(model.robot.point_positions(q, names))
        window = F[(frames[j - 1] + 1 if j else 0): k + 1]
        peak = np.linalg.norm(window, axis=2).argmax(axis=0)
        forces.append(window[peak, np.arange(len(names))])
    surfaces = [(s.name, s.point, s.tangent)
                for s in {c.surface.name: c.surface for c in model.contacts}.values()]
    axes = tuple("xyz"[a] for a in model.robot.axes)
    return contact_page(path, traj.t[frames], np.array(links), np.array(points),
                        np.array(forces), surfaces, axes,
                        f"{model.name}: {traj.t[-1]:g} s, contact forces as arrows")


def run(args) -> int:
    from contactmip.viz.contact import animate, plot_trajectory

    ratio = args.seconds / args.dt
    steps = round(ratio) if ratio < 2 * MAX_STEPS else None
    if steps is None or not 1 <= steps <= MAX_STEPS:
        raise InputError(f"--seconds {args.seconds:g} / --dt {args.dt:g} gives {ratio:.4g} steps; "
                         f"give between 1 and {MAX_STEPS}")
    frames = len(range(0, steps + 1, max(1, round(1.0 / (args.fps * args.dt)))))  # as animate
    if frames > MAX_FRAMES:
        raise InputError(f"--seconds {args.seconds:g} at --fps {args.fps} (--dt {args.dt:g}) "
                         f"gives {frames} GIF frames, more than {MAX_FRAMES}; lower --fps or "
                         f"--seconds")
    if args.contacts is not None and args.model != "humanoid":
        raise InputError("--contacts chooses the humanoid's contact pairs; the cart-pole has "
                         "only its two walls")
    model = humanoid(HumanoidConfig(contacts=args.contacts)) if args.contacts else \
        load_model(args.model)
    out = argtypes.writable_dir(args.out)
    html = argtypes.writable_file(args.html) if args.html else None
    v0 = DEFAULT_V0.get(args.model, []) if args.v0 is None else args.v0
    if len(v0) > model.n:
        raise InputError(f"--v0 has {len(v0)} values, {model.name} has {model.n} velocities "
                         f"({', '.join(model.state_names[model.n:])})")
    x0 = model.x_star.copy()
    x0[model.n: model.n + len(v0)] += v0
    controller = lqr(model) if args.controller == "lqr" else None
    sim = Simulator(model, dt=args.dt, relinearize=not args.fixed)
    traj = sim.rollout(x0, controller, steps)  # typed errors end as one line (contactmip.app.cli)
    stem = f"simulate_{model.name}"
    gif = animate(model, traj, out / f"{stem}.gif", fps=args.fps)
    png = plot_trajectory(model, traj, out / f"{stem}.png")
    np.savez(out / f"{stem}.npz", t=traj.t, x=traj.x, u=traj.u, w=traj.w, y=traj.y, z=traj.z,
             pair_names=np.array(traj.pair_names))
    dx = traj.x[-1] - model.x_star
    summary = {
        "model": model.name, "controller": args.controller, "x0": x0.tolist(), "dt": args.dt,
        "steps": steps, "relinearized": traj.relinearized, "check": traj.verify().to_dict(),
        "plant": (f"re-linearised at every step; every state within {sim.max_penetration:g} m "
                  f"of its surfaces" if traj.relinearized else
                  "fixed linearisation at x0 (the optimiser's model): its own gaps are 'check'; "
                  "away from x0 the true geometry below does not follow it"),
        "max_penetration_m": float(max(0.0, -min(model.gaps(x).min() for x in traj.x))),
        "peak_normal_force_N": dict(zip([c.name for c in model.contacts],
                                        traj.normal_forces().max(0).round(3).tolist())),
        "final_error_inf": float(np.abs(dx).max()),
        "running_cost": float(traj.dt * (np.einsum("ki,ij,kj->", traj.x[:-1] - model.x_star, model.Q,
                                                   traj.x[:-1] - model.x_star)
                                         + np.einsum("ki,ij,kj->", traj.u - model.u_star, model.R,
                                                     traj.u - model.u_star))),
        "files": [str(gif), str(png)] + ([str(html_view(model, traj, html, args.fps))] if html else []),
    }
    (out / f"{stem}.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps({k: summary[k] for k in ("model", "plant", "check", "max_penetration_m",
                                                "peak_normal_force_N", "final_error_inf",
                                                "files")}, indent=2))
    return 0
