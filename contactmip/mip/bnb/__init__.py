"""Our own QP-based branch and bound for convex MIQPs (issue #3): node relaxations by our sparse
dual active-set engine (or DAQP) with certified Lagrangian bounds, checked Farkas rays for
infeasibility, reliability branching, plunging best-bound search and contact-oriented
heuristics. Use it as ``solve(model, "bnb")``."""
from .nodeqp import NodeSolver, QPAnswer
from .search import Search, SearchOutcome, Settings
from .session import Session

__all__ = ["NodeSolver", "QPAnswer", "Search", "SearchOutcome", "Session", "Settings"]
