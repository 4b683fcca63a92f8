"""Node QP cost of bnb on the humanoid's horizon-10 MIQP (eq. 5.4; 1140 rows, 1112 columns, 380
binaries): ``python -m bench.bnb.nodeqp_humanoid [--count 6] [--seed S] [--limit 3]
[--engine auto|sparse|daqp ...]``.

Fresh instances (``bench.bnb.instances.humanoid_instance``: pushed standing states, warm start
from the cheaper rollout) from a seed printed each run; each solved by bnb with each ``--engine``
for ``--limit`` seconds, one BLAS thread. Per solve: node-solver set-up (the engine built on the
presolved box), root (set-up to the first node), node QP solves and their mean time, nodes, the
gap, and the process's CPU seconds (on a shared machine, wall / CPU is the contention). The same seed on two checkouts compares them on the same instances.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from bench.report import heldout_rng, heldout_seed, print_table


def one(std, ws, engine: str, limit: float) -> dict:
    from contactmip.mip import solve

    t0, c0 = time.perf_counter(), time.process_time()
    r = solve(std, "bnb", time_limit=limit, gap=1e-2, warm_start=ws,
              settings={"qp_engine": engine})
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    s = r.stats
    qp = max(s.get("qp", 0), 1)
    return {"engine": engine, "root_s": r.trace[0][0] if r.trace else float("nan"),
            "setup_s": s.get("setup_time", float("nan")), "nodes": r.nodes,
            "qp_solves": s.get("qp", 0), "ms_per_qp": 1e3 * s.get("qp_time", 0.0) / qp,
            "ms_per_node": 1e3 * wall / max(r.nodes, 1), "gap": r.gap, "status": r.status,
            "wall_s": wall, "cpu_s": cpu}


def main(argv=None):
    from bench.bnb.instances import humanoid_instance

    ap = argparse.ArgumentParser(prog="python -m bench.bnb.nodeqp_humanoid",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--seed", type=int, default=None, help="instance seed (default: fresh)")
    ap.add_argument("--limit", type=float, default=3.0)
    ap.add_argument("--engine", nargs="+", default=["auto"], choices=["auto", "sparse", "daqp"])
    args = ap.parse_args(argv)
    if args.count < 1 or not args.limit > 0:
        ap.error("--count must be >= 1 and --limit > 0")
    seed = heldout_seed(args.seed)
    rng = heldout_rng(seed, 22)
    load0 = os.getloadavg()
    rows = []
    for i in range(args.count):
        inst = humanoid_instance(rng)
        std = inst.model.compile()
        for engine in args.engine:
            row = {"instance": i, **one(std, inst.warm_start, engine, args.limit)}
            rows.append(row)
            print(row, flush=True)
    load1 = os.getloadavg()
    print_table(rows, ["instance", "engine", "setup_s", "root_s", "nodes", "qp_solves", "ms_per_qp",
                       "ms_per_node", "gap", "status", "cpu_s"],
                f"bnb on humanoid horizon-10 MIQPs (seed {seed}, limit {args.limit:g} s; load "
                f"average {load0[0]:.2f} -> {load1[0]:.2f})")
    for engine in args.engine:
        sel = [r for r in rows if r["engine"] == engine]
        print(f"{engine}: median root {np.median([r['root_s'] for r in sel]):.3f} s, "
              f"median ms/QP {np.median([r['ms_per_qp'] for r in sel]):.2f}, "
              f"median nodes {np.median([r['nodes'] for r in sel]):.0f}")


if __name__ == "__main__":
    main()
