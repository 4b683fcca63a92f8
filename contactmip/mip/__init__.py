"""The mixed-integer layer: a vectorised model, logic helpers with interval big-M, back-ends.

    from contactmip.mip import Model, solve
    m = Model()
    x = m.add_vars(4, lb=-1, ub=1); z = m.add_vars(4, kind="binary")
    m.implies(z, x <= 0); m.add(x.sum() >= 1); m.add_cost_squares(x - 0.5)
    result = solve(m, time_limit=10, gap=1e-3)   # result.check() re-verifies it
"""
from .errors import BackendUnavailable, ModelError, UnboundedBigMError
from .expr import Affine, Constraint, Var, vstack
from .model import Model
from .standard import StandardForm
from .result import Result
from .solve import BACKENDS, backend_available, solve

__all__ = ["Affine", "BACKENDS", "BackendUnavailable", "Constraint", "Model", "ModelError",
           "Result", "StandardForm", "UnboundedBigMError", "Var", "backend_available", "solve",
           "vstack"]
