"""Compile the mixed-integer layer's numba kernels into their on-disk cache (``cache=True``), so
that the first solve of a fresh installation loads them instead of compiling them. It solves small
generated MIQPs along every path that calls a kernel: both node QP engines, strong branching and
its reductions, infeasible nodes (Farkas rays), bound propagation and tightening, the residual
check, and a Session whose rows change in fixed columns. The command is
``python -m contactmip.app.precompile``."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from contactmip.mip import Model, solve

from .session import Session


@dataclass(frozen=True)
class WarmUp:
    """What :func:`compile_kernels` ran."""

    solves: int  # MIQPs solved by ``solve(..., "bnb")``
    session_solves: int  # re-solves of one Session at new rows
    seconds: float  # wall-clock time, compilation included


def warm_model(rng: np.random.Generator, n_x: int = 30, n_z: int = 12, shift: float = 0.0):
    """A random MIQP with a known feasible point: quadratic cost on ``x``, zero-cost boxed
    columns ``y`` tied to ``x`` by equalities, binaries switching rows on and off; ``shift``
    moves one fixed column's coefficient (a controller tick's new linearisation)."""
    m = Model("warm-up")
    x = m.add_vars(n_x, lb=-2.0, ub=2.0, name="x")
    y = m.add_vars(4, lb=-20.0, ub=20.0, name="y")
    s = m.add_vars(1, lb=1.0, ub=1.0, name="state")
    z = m.add_vars(n_z, kind="binary", name="z")
    x0 = rng.uniform(-1, 1, n_x)
    z0 = rng.integers(0, 2, n_z).astype(float)
    a = rng.normal(size=(n_z, n_x))
    c = np.where(z0 > 0, a @ x0 + rng.uniform(0.0, 0.3, n_z), rng.normal(size=n_z))
    m.implies(z, a @ x <= c)
    m.implies(z, x[:n_z] >= -1.5, when=0)
    m.add(y - rng.normal(size=(4, n_x)) @ x - (1.0 + shift) * s == 0.0)
    m.add(z.sum() >= 1.0)
    m.add_cost_squares((rng.normal(size=(n_x, n_x)) + 2 * np.eye(n_x)) @ x + rng.normal(size=n_x))
    m.add_cost_linear(0.1 * z.sum())
    return m


def compile_kernels() -> WarmUp:
    """Run every kernel path once (module doc); returns what it ran."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    solves = 0
    for engine in ("sparse", "daqp"):
        for k in range(3):
            m = warm_model(rng)
            for tighten in ("none", "propagate"):
                r = solve(m, "bnb", gap=1e-6, tighten=tighten, settings={"qp_engine": engine})
                r.check()
            solve(m, "bnb", gap=0.3, warm_start=r, settings={"qp_engine": engine, "plunge": 1.0})
            solves += 3
    infeasible = warm_model(rng, 30, 2)
    z = infeasible.add_vars(2, kind="binary", name="w")
    infeasible.add(2.0 * z.sum() == 1.0)             # feasible relaxation, no integer point
    solve(infeasible, "bnb")
    solves += 1
    std = warm_model(np.random.default_rng(1)).compile()
    ses = Session(std)
    shifts = (0.0, 0.1, 0.2)
    for shift in shifts:
        ses.solve(std=warm_model(np.random.default_rng(1), shift=shift).compile(), gap=1e-6)
    return WarmUp(solves, len(shifts), time.perf_counter() - t0)
