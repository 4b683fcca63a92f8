"""The mixed-integer layer: a vectorised model, logical constraints as interval big-M rows,
one ``solve`` over several back-ends (thesis 5.3.2: the MIQP of eq. 5.4, complementarity as
binaries, eq. 5.5, big-M, eqs. 5.6-5.7).

    from contactmip.mip import Model, solve
    m = Model()
    x = m.add_vars(4, lb=-1, ub=1); z = m.add_vars(4, kind="binary")
    m.implies(z, x <= 0); m.add(x.sum() >= 1); m.add_cost_squares(x - 0.5)
    result = solve(m, time_limit=10, gap=1e-3)   # result.check().ok re-verifies it

Modules, and what may change in each without touching another package:

- ``expr``: affine expressions and variables (operators, stacking).
- ``model``: building a model (``Model``: variables, rows, cones, cost, ``implies``,
  ``complementarity``) and ``compile``; new modelling helpers go here.
- ``bigm``: big-M rows and the interval arithmetic that sizes M; how M is chosen.
- ``tighten``: model-level bound tightening before big-M (propagation, LP bounds).
- ``standard``: the compiled ``StandardForm`` (and ``Cone``) every back-end reads, its cost and
  residuals; its fields are the contract with the back-ends and ``io``.
- ``kernels``: compiled loops the model and back-ends share (interval rows, propagation,
  violations, cost).
- ``adapters``: Clarabel, HiGHS and PSD factoring for every package; solver tolerances and
  status mapping live here.
- ``convex``: the convex relaxation (Clarabel), for warm starts and reference solutions.
- ``warmstart``: turning a vector, a Result or ``{Var: values}`` into a checked warm start.
- ``solve``: option checks, the default back-end per problem class, the Result's final form.
- ``result``: ``Result`` (a ``contactmip.outcome.Outcome``) and its ``check()`` Report.
- ``backends/``: one module per solver (``scip``, ``gurobi``, ``bnb``) with ``available()``
  and ``solve(std, ...)``; per-class presets are each back-end's ``PRESETS``.
- ``bnb/``: our branch and bound (search, node QPs, engines, branching, heuristics, its root
  presolve and kernels, ``Session`` for controller ticks); its knobs are ``bnb.Settings``.
- ``io/``: model files by format (``mps``, ``lp``, shared ``common``).
- ``errors``, ``quiet``: typed errors; silencing solver output.

Every default that was measured is explained, with its bench command, in docs/tuning.md.
"""
from .errors import BackendUnavailable, ModelError, UnboundedBigMError
from .expr import Affine, Constraint, Var, vstack
from .model import Model
from .standard import StandardForm
from .result import Result
from .solve import BACKENDS, backend_available, clock_settings, solve

__all__ = ["Affine", "BACKENDS", "BackendUnavailable", "Constraint", "Model", "ModelError",
           "Result", "StandardForm", "UnboundedBigMError", "Var", "backend_available",
           "clock_settings", "solve", "vstack"]
