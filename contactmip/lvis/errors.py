"""Typed errors of the LVIS pipeline: each names what is wrong and where."""
from __future__ import annotations
from contactmip.errors import ContactMipError


class LVISError(ContactMipError, RuntimeError):
    """Base class of the LVIS pipeline's errors."""


class SampleCheckError(LVISError):
    """A sample failed its own check: J_lb > J_ub, or J_ub is not the cost of its trajectory
    re-simulated on the optimiser's model (thesis 5.3.2). Either is a bug, never data."""


class NoContactModeError(LVISError):
    """The one-step problem has no feasible contact mode at this state (thesis 5.3.4)."""


class DatasetError(LVISError):
    """A dataset directory or shard is unusable (bad manifest, duplicated keys, wrong schema)."""


class RunDirError(LVISError):
    """A run directory is missing, or was made with a configuration that differs from the one
    asked for."""


class OneStepLimitError(NoContactModeError):
    """A tick of the one-step MIQP reached its time limit without a feasible input, or its
    answer failed the re-check against the tick's rows (thesis 5.3.4)."""
