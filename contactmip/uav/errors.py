"""Typed errors of the UAV planner: each names what is wrong."""
from contactmip.errors import ContactMipError


class UAVError(ContactMipError, ValueError):
    """Malformed planner input (shapes, degrees, bases, options)."""


class StartOutsideRegionsError(UAVError):
    """The start (or goal) position lies in no safe region (after the robot radius is taken)."""


class DisconnectedRegionsError(UAVError):
    """No chain of overlapping regions joins the start to the goal within the number of pieces."""


class InfeasiblePlanError(ContactMipError, RuntimeError):
    """The solver proved that no trajectory satisfies the constraints, or found none in time."""
