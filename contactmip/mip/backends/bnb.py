"""Our own branch and bound (:mod:`contactmip.mip.bnb`) behind the common back-end signature.

Binary/integer MIQPs with a cost strictly convex on the columns it touches and finite bounds on
the others; anything else raises :class:`BackendUnavailable` naming the reason (use SCIP).
``settings`` override :class:`contactmip.mip.bnb.Settings` fields (defaults there, then the
problem class's ``PRESETS``).
"""
from __future__ import annotations

import time

import numpy as np
from threadpoolctl import ThreadpoolController

from ..standard import StandardForm
from ..result import Result

# per problem class, over the Settings defaults (docs/tuning.md, "bnb presets")
PRESETS: dict[str, dict] = {"uav": {"propagate": 0, "eps": 1e-3}}


def available() -> bool:
    try:
        import daqp  # noqa: F401
        import highspy  # noqa: F401
    except ImportError:
        return False
    return True


_blas = None  # threadpoolctl's view of the BLAS libraries loaded, made at the first solve


def solve(std: StandardForm, *, time_limit, gap, warm_start, threads, settings, verbose) -> Result:
    global _blas
    from ..bnb import Search, Settings

    cfg = {**PRESETS.get(std.problem_class, {}), **settings}
    s = Settings.from_dict(cfg)
    _blas = _blas or ThreadpoolController()
    t0 = time.perf_counter()
    # the search is one thread: BLAS threads only wait on its small products (and, on a busy
    # machine, wait for a core: docs/tuning.md)
    with _blas.limit(limits=1, user_api="blas"):
        out = Search(std, s).run(time_limit, gap, warm_start)
    elapsed = time.perf_counter() - t0
    if verbose:
        print(f"bnb: {out.status} obj {out.objective:.6g} bound {out.bound:.6g} "
              f"nodes {out.nodes} ({out.stats['nodes_per_s']:.0f}/s) {elapsed:.3f}s")
    x = None if out.x is None else np.asarray(out.x, dtype=float)
    return Result(status=out.status, x=x, objective=out.objective, bound=out.bound, time=elapsed,
                  nodes=out.nodes, backend="bnb", message=out.message,
                  settings={**cfg, "threads": 1}, stats=out.stats, trace=out.trace)
