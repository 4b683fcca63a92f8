"""Typed errors of the contact layer: each names what is wrong and where."""
from __future__ import annotations
from contactmip.errors import ContactMipError, InputError


class ContactError(ContactMipError, ValueError):
    """Base class: a contact model, state or input is not usable."""


class URDFError(ContactError):
    """A URDF is missing, unreadable, or lacks a part the contact layer needs (frame, joint)."""


class ModelFileError(ContactError, InputError):
    """A model file (``contact.spec``) is unusable, or a model name is unknown: ``path`` is the
    file (``None`` for a name), ``field`` the dotted field name (``None`` for the whole file)."""

    def __init__(self, path, field: str | None, problem: str):
        self.path = None if path is None else str(path)
        self.field, self.problem = field, problem
        where = [w for w in (self.path, field) if w is not None]
        super().__init__(": ".join([*where, problem]))


class InvalidStateError(ContactError):
    """A state or input has the wrong shape or is not finite (NaN, inf)."""


class InputLimitError(ContactError):
    """An input is beyond its effort limit."""


class PenetrationError(ContactError):
    """A state has a contact point inside a surface by more than the tolerance."""


class StateBoundsError(ContactError):
    """A state (or a trajectory value) lies outside the bounds of the model or the horizon."""


class LCPFailure(ContactMipError, RuntimeError):
    """The LCP solver ended without a solution it could verify (ray termination, cycling limit,
    or a residual above tolerance); no values are returned in that case."""


class EngineUnavailable(ContactMipError, RuntimeError):
    """An independent physics engine (MuJoCo) is not installed."""


class SimulationError(ContactMipError, RuntimeError):
    """A simulated step produced a state that cannot be trusted (not finite, or a contact
    deeper inside a surface than the simulator's limit); the message names the step."""


class ParameterError(ContactError, InputError):
    """An environment parameter (``contact.params``) is unknown to the model, or its value is
    not usable (not finite, not positive, or it puts the nominal posture inside a surface)."""
