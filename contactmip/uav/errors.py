"""Typed errors of the UAV planner: each names what is wrong."""
from contactmip.errors import ContactMipError, InputError


class UAVError(ContactMipError, ValueError):
    """Malformed planner input (shapes, degrees, bases, options)."""


class StartOutsideRegionsError(UAVError):
    """The start (or goal) position lies in no safe region (after the robot radius is taken)."""


class DisconnectedRegionsError(UAVError):
    """No chain of overlapping regions joins the start to the goal within the number of pieces."""


class InfeasiblePlanError(ContactMipError, RuntimeError):
    """The solver proved that no trajectory satisfies the constraints, or found none in time."""


class WorldFileError(UAVError, InputError):
    """A world or plan file is unusable (unreadable, malformed JSON, wrong dimensions, NaN, an
    end point outside the domain or in an obstacle); the message names the field."""


class PlanFileError(UAVError, InputError):
    """A plan file is unreadable or malformed; the message names the field."""
