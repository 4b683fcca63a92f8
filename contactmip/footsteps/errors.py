"""Typed errors of the footstep planner: each says what is wrong."""
from contactmip.errors import ContactMipError


class FootstepProblemError(ContactMipError, ValueError):
    """A footstep problem or its parameters are malformed (shapes, signs, unknown fields)."""


class FootstepInfeasible(ContactMipError, RuntimeError):
    """No footstep plan exists: ``reason`` says why (a start foot outside every region, or the
    solver proved the constraints infeasible, e.g. the goal unreachable in N steps)."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)


class FootstepSolveError(ContactMipError, RuntimeError):
    """The solver stopped without any plan (time limit before a first incumbent, or an error)."""
