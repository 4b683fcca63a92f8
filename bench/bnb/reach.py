"""Root levers of the humanoid horizon MIQP under bnb (issue 22), on the workload's states.

Instances are ``bench.bnb.workload``'s humanoid ones (a push of the evaluation grid, an LQR
rollout on the re-linearised plant, one visited state; fresh printed seed). Each MIQP (eq. 5.4,
``lvis.trajopt.build_trajopt``) is prepared one way per variant:

- ``box``: today's model (``add_horizon(bounds="box")``), bnb's own root presolve only;
- ``probe``: ``contactmip.mip.probing.probe`` (probing on binaries, then big-M coefficients
  re-derived from the tightened box, rounds until nothing moves);
- ``reach``: ``add_horizon(bounds="reach")`` (one-step LP bounds, ``contactmip.contact.reach``);
- ``reach+probe``: both;
- ``obbt`` (``--obbt``): ``Model.compile(tighten="lp")`` (one LP per column a big-M row reads,
  M re-derived, propagation), on the first ``--obbt`` instances only (it is slow).

Per variant: the preparation's CPU and wall seconds, binaries fixed, median M, bnb's root bound
(``node_limit`` 1) and the sample's default solve path (``lvis.sample``: the restrictions for
half the limit, then bnb, ``--limit`` s wall clock, rollout warm start): bound, incumbent, gap,
nodes, CPU / wall. Then, once per instance, the ``box`` model by bnb for ``--long`` s from the
best incumbent so far (its anytime bound at 1, 3, 10 and 30 s: relaxation or search?), the share
of the root relaxation's pairs with both sides positive (force where the gap is open), the
relaxation with the contact or joint-limit binaries fixed to the best point's modes (an upper
limit on any lever that tightens only that group, ``modes_fixed``), and the velocity bound one
step of the energy argument gives (``energy_velocity``). "best" is the lowest incumbent of any
run (``--reference S``: also an S-second sample solve first). Writes bench/results/reach.json;
``--seed S`` repeats a run.

    python -m bench.bnb.reach [--instances 6] [--limit 3] [--long 30] [--obbt 2] [--reference 0]
                              [--variants box probe reach reach+probe] [--seed S]
"""
from __future__ import annotations

import argparse
import json
import os
import secrets
import time
from functools import partial
from unittest import mock

import numpy as np

from bench.report import RESULTS, machine, print_table

VARIANTS = ("box", "probe", "reach", "reach+probe", "obbt")
TRACE_AT = (1.0, 3.0, 10.0, 30.0)


def clocks():
    return time.process_time(), time.perf_counter()


def since(c):
    return time.process_time() - c[0], time.perf_counter() - c[1]


def prepare(suite, x0, variant):
    """(std, trajopt, warm start values, prep CPU s, prep wall s, probing stats) of a variant."""
    from contactmip.contact import add_horizon
    from contactmip.lvis import trajopt
    from contactmip.lvis.sample import warm_start
    from contactmip.mip.probing import probe

    c = clocks()
    opts = {"bounds": "reach"} if variant.startswith("reach") else {}
    with mock.patch.object(trajopt, "add_horizon", partial(add_horizon, **opts)):
        to = trajopt.build_trajopt(suite.cm, x0, lqr_ctrl=suite.lqr)
    std = to.model.compile("lp" if variant == "obbt" else "none")
    info = {}
    if variant.endswith("probe"):
        P = probe(std)
        std = P.std
        info = {"probe_fixed": P.fixed, "probe_tightened": P.tightened,
                "probe_coefficients": P.coefficients, "probes": P.probes}
    cpu, wall = since(c)
    _, ws, _, _ = warm_start(to, suite.warm_controllers())
    return std, to, ws, cpu, wall, info


def median_M(std) -> float:
    """Median |coefficient| of the binaries in the big-M rows (after any re-derivation)."""
    A = std.A.tocsc()
    z = np.flatnonzero(std.integer)
    vals = np.abs(np.concatenate([A.data[A.indptr[j]:A.indptr[j + 1]] for j in z]))
    vals = vals[vals > 0]
    return float(np.median(vals)) if vals.size else 0.0


def sample_solve(std, to, ws, limit):
    from contactmip.lvis.restrict import RESTRICTIONS, solve_restricted

    c = clocks()
    r, _ = solve_restricted(std, to, "bnb", limit, 0.01, warm_start=ws, restrictions=RESTRICTIONS,
                            share=0.5, clearance=0.05, clock="wall")
    cpu, wall = since(c)
    return r, {"bound": r.bound, "incumbent": r.objective, "gap": r.gap, "nodes": r.nodes,
               "cpu": cpu, "wall": wall, "status": r.status, "check_ok": r.check(tol=1e-4).ok}


def root_bound(std, limit) -> dict:
    from contactmip.mip import solve

    c = clocks()
    r = solve(std, "bnb", gap=0.01, time_limit=limit, settings={"node_limit": 1})
    cpu, wall = since(c)
    return {"root": r.bound, "root_cpu": cpu, "root_wall": wall}


def open_pairs(std, to, w_tol=1e-2, y_tol=1e-3) -> dict:
    """Share of pairs (per force kind) where the root relaxation (Clarabel) has the force above
    ``w_tol`` (body weights) and the gap above ``y_tol``: force where the surface is not
    touched (the thresholds keep an interior point's tiny positive values out)."""
    from contactmip.mip.convex import solve_relaxation

    rel = solve_relaxation(std)
    if rel.x is None:
        return {}
    hz = to.horizon
    lcs = hz.lcs
    x = rel.x
    X, U = x[hz.x.idx], x[hz.w.idx]
    out = {"relaxation": rel.objective}
    for kind, sl in lcs.slices.items():
        if sl.stop == sl.start:
            continue
        y = np.array([lcs.gaps(X[k + 1], U[k])[sl] for k in range(hz.N)])
        w = U[:, sl]
        out[f"open_{kind}"] = float(np.mean((w > w_tol) & (y > y_tol)))
    return out


GROUPS = {"contacts": ("cn", "beta", "lam"), "limits": ("jlo", "jhi"),
          "both": ("cn", "beta", "lam", "jlo", "jhi")}
PREFIXES = (1, 3, 5)  # steps whose binaries are all fixed (modes_fixed)


def modes_fixed(std, to, x) -> dict:
    """The relaxation (Clarabel) with one group of binaries fixed to the modes of the feasible
    point ``x``. Any reformulation that only tightens that group's disjunctions (bounds, M, a
    hull per contact) keeps every point of this restricted relaxation, so its root is at most
    this value: an upper limit on what such a lever can give. ``steps_k``: every binary of the
    first k steps fixed instead (what branching on those steps first can reach at most)."""
    from contactmip.mip.convex import solve_relaxation

    hz = to.horizon
    z = np.round(x[hz.z.idx])
    out = {}
    for g, kinds in GROUPS.items():
        fix = {}
        for k in kinds:
            sl = hz.lcs.slices[k]
            fix.update(zip(hz.z.idx[:, sl].reshape(-1).tolist(), z[:, sl].reshape(-1).tolist()))
        out[f"fixed_{g}"] = solve_relaxation(std, fix=fix).objective
    for k in PREFIXES:
        fix = dict(zip(hz.z.idx[:k].reshape(-1).tolist(), z[:k].reshape(-1).tolist()))
        out[f"steps_{k}"] = solve_relaxation(std, fix=fix).objective
    return out


def energy_velocity(cm, lcs, x0) -> float:
    """Median over coordinates of (one-step energy bound on |v_j|) / v_max_j. The contact and
    joint-limit forces do no positive work at the next velocity (a force needs its gap closed,
    eq. 5.3, so the normal or limit velocity is <= 0 and friction opposes sliding), so
    ``|v+|_H <= |v|_H + h max |B u + c|_{H^-1}`` (eq. 5.1a with H the mass matrix) and
    ``|v+_j| <= |v+|_H sqrt((H^-1)_jj)``; the effort box at x0 only (a lower estimate)."""
    n, h = cm.n, lcs.dt
    H = lcs.Ex[:n, n:]
    Hi = np.linalg.inv(H)
    L = np.linalg.cholesky(Hi)
    Cq = -lcs.Fx[:n, :n] / h
    Cv = (-lcs.Fx[:n, n:] - H) / h
    c0 = lcs.e0[:n] / h + Cq @ x0[:n] + Cv @ x0[n:]
    A, r0 = L.T @ cm.B, L.T @ c0
    mid, rad = (cm.u_lo + cm.u_hi) / 2, (cm.u_hi - cm.u_lo) / 2
    beta = np.linalg.norm(np.abs(r0 + A @ mid) + np.abs(A) @ rad)
    s = np.sqrt(x0[n:] @ H @ x0[n:]) + h * beta
    return float(np.median(s * np.sqrt(np.diag(Hi)) / cm.v_max))


def long_run(std, best_x, long) -> dict:
    """bnb on ``std`` for ``long`` s from the best point: its bound at TRACE_AT seconds."""
    from contactmip.mip import solve

    c = clocks()
    r = solve(std, "bnb", gap=0.01, time_limit=long, warm_start=best_x)
    cpu, wall = since(c)
    trace = {}
    for t in TRACE_AT:
        before = [b for tt, b, _ in r.trace if tt <= t]
        trace[f"bound_{t:g}s"] = before[-1] if before else -np.inf
    return {**trace, "long_bound": r.bound, "long_objective": r.objective, "long_nodes": r.nodes,
            "long_cpu": cpu, "long_wall": wall}


def measure(suite, x0, variants, limit, long, reference=0.0) -> dict:
    row = {}
    best, best_x, base = np.inf, None, None
    if reference > 0:  # a longer sample solve whose incumbent enters best
        std, to, ws, *_ = prepare(suite, x0, "box")
        r, row["reference"] = sample_solve(std, to, ws, reference)
        if r.x is not None:
            best, best_x = r.objective, r.x
    for v in variants:
        std, to, ws, cpu, wall, info = prepare(suite, x0, v)
        z = np.flatnonzero(std.integer)
        r, res = sample_solve(std, to, ws, limit)
        row[v] = {"prep_cpu": cpu, "prep_wall": wall, "fixed": int((std.lb[z] == std.ub[z]).sum()),
                  "median_M": median_M(std), **info, **root_bound(std, limit), **res}
        if v == "box":
            base = (std, to)
            row.update(open_pairs(std, to))
            row["energy_v_over_vmax"] = energy_velocity(suite.cm, to.horizon.lcs, x0)
        if r.x is not None and r.objective < best:
            best, best_x = r.objective, r.x
    if base is not None and best_x is not None:
        row.update(modes_fixed(*base, best_x))
    if long > 0 and base is not None:
        row.update(long_run(base[0], best_x, long))
        best = min(best, row["long_objective"])
    row["best"] = best
    return row


def summary(rows, variants):
    out = []
    for v in variants:
        rs = [(r[v], r["best"]) for r in rows if v in r]
        if not rs:
            continue
        fin = [(x, b) for x, b in rs if np.isfinite(b) and b > 0]

        def med(key):
            return float(np.median([x[key] for x, _ in rs]))
        out.append({"variant": v, "instances": len(rs), "fixed": med("fixed"),
                    "median_M": med("median_M"), "prep_cpu": med("prep_cpu"),
                    "prep_wall": med("prep_wall"),
                    "root/best": float(np.median([x["root"] / b for x, b in fin])) if fin else np.nan,
                    "bound/best": float(np.median([x["bound"] / b for x, b in fin])) if fin else np.nan,
                    "median_gap": med("gap"), "le_1pct": float(np.mean([x["gap"] <= 0.01 for x, _ in rs])),
                    "nodes_per_cpu_s": float(np.median([x["nodes"] / max(x["cpu"], 1e-9) for x, _ in rs])),
                    "cpu/wall": float(sum(x["cpu"] for x, _ in rs) / max(sum(x["wall"] for x, _ in rs), 1e-9)),
                    "check_failures": int(sum(not x["check_ok"] for x, _ in rs))})
    return out


def diagnosis(rows) -> list[dict]:
    """Per instance, over best: the box model's bnb root (presolve and root strong branching
    included), its bound during the long run, its plain relaxation (Clarabel) and that
    relaxation with one group of modes fixed (compare these with the plain relaxation)."""
    out = []
    for r in rows:
        b = r["best"]
        if not (np.isfinite(b) and b > 0):
            continue
        out.append({"state": r["state"], "best": b, "root": r["box"]["root"] / b,
                    **{f"{t:g}s": r.get(f"bound_{t:g}s", np.nan) / b for t in TRACE_AT},
                    "long_nodes": r.get("long_nodes", 0),
                    "relaxation": r.get("relaxation", np.nan) / b,
                    **{f"fixed_{g}": r.get(f"fixed_{g}", np.nan) / b for g in GROUPS},
                    **{f"steps_{k}": r.get(f"steps_{k}", np.nan) / b for k in PREFIXES},
                    "open_cn": r.get("open_cn", np.nan), "open_jlo": r.get("open_jlo", np.nan)})
    return out


def main(argv=None):
    from .workload import draw, make_suite

    ap = argparse.ArgumentParser(prog="python -m bench.bnb.reach", description=__doc__.split("\n")[0])
    ap.add_argument("--instances", type=int, default=6)
    ap.add_argument("--limit", type=float, default=3.0, help="wall seconds per sample solve")
    ap.add_argument("--long", type=float, default=30.0, help="seconds of the long box run (0: none)")
    ap.add_argument("--obbt", type=int, default=0, metavar="K", help="obbt on the first K instances")
    ap.add_argument("--reference", type=float, default=0.0, metavar="S",
                    help="a sample solve of S s whose incumbent enters best (0: none)")
    ap.add_argument("--variants", nargs="+", choices=VARIANTS[:-1], default=list(VARIANTS[:-1]))
    ap.add_argument("--seed", type=int, default=None, help="repeat a run (default: fresh)")
    ap.add_argument("--out", default=str(RESULTS / "reach.json"))
    a = ap.parse_args(argv)
    if a.instances < 1:
        ap.error("--instances must be >= 1")
    if not a.limit > 0 or a.long < 0 or a.obbt < 0 or a.reference < 0:
        ap.error("--limit must be > 0, --long, --obbt and --reference >= 0")
    seed = secrets.randbits(32) if a.seed is None else a.seed
    print(f"seed {seed} (repeat with --seed {seed})", flush=True)
    suite = make_suite("humanoid")
    warm = draw(suite, np.random.default_rng([seed, 1]))  # untimed: compiled kernels load once
    measure(suite, warm.x0, ["box"], 1.0, 0.0)
    rng = np.random.default_rng([seed, 0])
    rows = []
    env = {"loadavg_start": os.getloadavg()}
    for i in range(a.instances):
        inst = draw(suite, rng)
        variants = list(a.variants) + (["obbt"] if i < a.obbt else [])
        row = {"state": i, "x0": inst.x0.tolist(), **inst.meta,
               **measure(suite, inst.x0, variants, a.limit, a.long, a.reference)}
        rows.append(row)
        write(a.out, seed, a, rows, env)
        print(f"{i}: best {row['best']:.5g}; " + ", ".join(
            f"{v} root {row[v]['root']:.4g} bound {row[v]['bound']:.4g} inc {row[v]['incumbent']:.4g}"
            for v in variants) + "; box bound at " + ", ".join(
            f"{t:g}s {row.get(f'bound_{t:g}s', np.nan):.4g}" for t in TRACE_AT), flush=True)
    env["loadavg_end"] = os.getloadavg()
    write(a.out, seed, a, rows, env)
    print_table(summary(rows, VARIANTS), ["variant", "instances", "fixed", "median_M", "prep_cpu",
                                          "prep_wall", "root/best", "bound/best", "median_gap",
                                          "le_1pct", "nodes_per_cpu_s", "cpu/wall",
                                          "check_failures"],
                f"humanoid, median per instance; {a.limit:g} s sample solves, seed {seed}")
    diag = diagnosis(rows)
    if diag:
        print_table(diag, list(diag[0]), f"box model, bounds / best: root, bnb's bound at "
                    f"{a.long:g} s run's times, relaxation with one group of modes fixed to the "
                    f"best point's")
    print(f"wrote {a.out}")


def write(path, seed, a, rows, env):
    """The JSON so far (rewritten after every instance, so an interrupted run keeps its rows)."""
    RESULTS.mkdir(exist_ok=True)
    with open(path, "w") as f:
        json.dump({"seed": seed, "limit": a.limit, "long": a.long, "machine": machine(),
                   "env": env, "summary": summary(rows, VARIANTS), "diagnosis": diagnosis(rows),
                   "rows": rows}, f, indent=1,
                  default=float)


if __name__ == "__main__":
    main()
