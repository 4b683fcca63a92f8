"""`contactmip demo --out DIR`: the main demo, a few minutes end to end, figures in DIR.

Each section shows one system and writes its figures; sections for systems not yet installed in
this checkout are skipped with a note.
"""
from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main demo (a few minutes), figures to --out")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run)


def mip_section(out: Path, rng: np.random.Generator) -> dict:
    """A point robot's path through a field of boxes: each waypoint must avoid each box by one of
    its four faces (big-M disjunction, 4 binaries per waypoint and box), shortest squared steps."""
    from contactmip.mip import Model, solve

    boxes = [np.array([[2.0, 1.0], [4.0, 4.5]]), np.array([[5.0, 3.5], [7.0, 9.0]]),
             np.array([[1.0, 6.0], [3.5, 8.0]])]
    start, goal, N = np.array([0.5, 0.5]), np.array([9.0, 9.0]), 14
    m = Model("waypoints")
    p = m.add_vars((N, 2), lb=0.0, ub=10.0, name="p")
    m.add(p[0] == start)
    m.add(p[N - 1] == goal)
    for k, (lo, hi) in enumerate(boxes):
        z = m.add_vars((N, 4), kind="binary", name=f"side{k}")
        m.exactly_one(z, axis=1)
        # side 0: x <= lo_x, 1: x >= hi_x, 2: y <= lo_y, 3: y >= hi_y (for the whole segment:
        # both ends of each segment share a side, so segments cannot cut corners)
        for end in (slice(0, N - 1), slice(1, N)):
            pe, ze = p[end], z[: N - 1]
            m.implies(ze[:, 0], pe[:, 0] <= lo[0])
            m.implies(ze[:, 1], pe[:, 0] >= hi[0])
            m.implies(ze[:, 2], pe[:, 1] <= lo[1])
            m.implies(ze[:, 3], pe[:, 1] >= hi[1])
    m.add_cost_squares(p[1:, 0] - p[:-1, 0])
    m.add_cost_squares(p[1:, 1] - p[:-1, 1])
    result = solve(m, "scip", time_limit=60, gap=1e-3)
    check = result.check()
    print(f"  mip: {result.status}, cost {result.objective:.4f}, bound {result.bound:.4f}, "
          f"gap {result.gap:.2e}, {result.nodes} nodes, {result.time:.2f} s, check ok={check.ok}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 5))
    for lo, hi in boxes:
        ax.add_patch(plt.Rectangle(lo, *(hi - lo), color="0.6"))
    path = result.value(p)
    ax.plot(path[:, 0], path[:, 1], "o-", color="C0")
    ax.set(xlim=(0, 10), ylim=(0, 10), aspect="equal",
           title=f"MIQP path, {3 * 4 * N} binaries, gap {result.gap:.1e}")
    fig.savefig(out / "mip_waypoints.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return {"mip": result.summary(), "mip_check_ok": check.ok}


def cli_section(argv: list[str]):
    """A demo section that runs one `contactmip` subcommand with its figures under DIR/<name>."""
    def section(out: Path, rng: np.random.Generator) -> dict:
        from contactmip.app.cli import main
        code = main([*argv, "--out", str(out / argv[0])])
        if code != 0:
            raise RuntimeError(f"demo step `contactmip {' '.join(argv)}` exited with {code}")
        return {argv[0]: {"argv": argv, "exit": code}}
    return section


def lvis_section(out: Path, rng: np.random.Generator) -> dict:
    """LVIS on the cart-pole (thesis 5.4.1): the shipped trained run evaluated afresh on the full
    11 x 11 grid beside its stored result, then a short training from scratch and its 5 x 5 grid
    to show the pipeline running (the shipped run's own command retrains it at full budget)."""
    from contactmip.app.cli import main
    from contactmip.lvis import shipped
    figs, run = out / "lvis", out / "lvis" / "short-run"
    prov = shipped.provenance("cartpole")
    print(f"  shipped run 'cartpole': {prov['samples']} samples, trained by "
          f"`{prov['train_command']}` at {prov['code_version'][:10]}")
    steps = [["lvis", "eval", "--run", "cartpole", "--grid", "11", "--slice-samples", "0",
              "--out", str(figs / "shipped")],
             ["lvis", "train", "--model", "cartpole", "--minutes", "1", "--steps", "25",
              "--epochs", "100", "--batch-size", "16", "--quiet", "--out", str(run)],
             ["lvis", "eval", "--run", str(run), "--grid", "5", "--slice-samples", "0",
              "--out", str(figs / "short-run")]]
    shutil.rmtree(run, ignore_errors=True)  # the short run starts afresh every time
    for argv in steps:
        if main(argv) != 0:
            raise RuntimeError(f"demo step `contactmip {' '.join(argv)}` exited non-zero")
    live = json.loads((figs / "shipped" / "eval.json").read_text())["summary"]["controllers"]
    stored = prov["evaluation"]["controllers"]
    for name in stored:
        print(f"  {name:>18}: {live[name]['stabilised']:3d} / {live[name]['runs']} stabilised "
              f"(stored: {stored[name]['stabilised']})")
    return {"lvis": {"shipped": {k: v["stabilised"] for k, v in live.items()},
                     "stored": {k: v["stabilised"] for k, v in stored.items()},
                     "figures": str(figs)}}


SECTIONS = [
    ("mixed-integer layer", mip_section),
    ("IRIS regions, automatically seeded (thesis 3.2.1)",
     cli_section(["iris", "--world", "random2d", "--obstacles", "30", "--regions", "6"])),
    ("terrain: heightmap, safe cells, regions with planes (thesis 4.1.1)",
     cli_section(["terrain", "--scene", "cinderblocks"])),
    ("mixed-integer footstep plan on random stepping stones (thesis Fig. 2-2)",
     cli_section(["footsteps", "--scene", "random", "--seed", "1", "--steps", "6"])),
    ("UAV trajectory inside convex regions for all t, then the min-snap re-solve (Fig. 3-4)",
     cli_section(["uav", "--scene", "simple", "--degree", "3", "--smooth"])),
    ("cart-pole thrown at a wall, LQR, Stewart-Trinkle time stepping (thesis 5.3.1)",
     cli_section(["simulate", "--model", "cartpole", "--v0", "4", "2"])),
    ("LVIS on the cart-pole: the shipped run's 11 x 11 grid, then a 1-minute training (thesis 5.4.1)",
     lvis_section),
]


def run(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    summary = {}
    for title, section in SECTIONS:
        t0 = time.perf_counter()
        print(f"[demo] {title}")
        summary.update(section(out, rng))
        print(f"  ({time.perf_counter() - t0:.1f} s)")
    (out / "demo.json").write_text(json.dumps(summary, indent=1))
    print(f"[demo] figures and demo.json in {out}/")
    return 0
