"""Typed errors of the mixed-integer layer: each names what is wrong."""
from contactmip.errors import ContactMipError, InputError


class ModelError(ContactMipError, ValueError):
    """A model is malformed: wrong shapes, NaN or infinite data, unknown variables."""


class UnboundedBigMError(ModelError):
    """A big-M implication involves a variable without a finite bound on the side it needs."""

    def __init__(self, variable: str, side: str, constraint: str):
        self.variable, self.side, self.constraint = variable, side, constraint
        super().__init__(
            f"big-M for {constraint!r} needs a finite {side} bound on variable {variable!r}; "
            f"give it bounds (no silent 1e6 is used)")


class BackendUnavailable(ContactMipError, RuntimeError):
    """A solver back-end is not installed or not licensed for this model."""


class SolveOptionError(InputError):
    """An option of ``solve`` is out of range or of the wrong type (gap, time_limit, threads,
    tighten, settings); the message names it and what is accepted."""


class UnknownBackendError(SolveOptionError):
    """The back-end name is none of ``contactmip.mip.BACKENDS``."""
