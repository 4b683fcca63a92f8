"""Typed errors of the geometry layer: each names what is wrong with which input."""
from contactmip.errors import ContactMipError


class GeometryError(ContactMipError, ValueError):
    """Base class: malformed geometric input."""


class NonFiniteInputError(GeometryError):
    """An array that must be finite holds NaN or infinity."""


class DimensionMismatchError(GeometryError):
    """Arrays that must share an ambient dimension do not."""


class EmptyPolytopeError(GeometryError):
    """A polytope (or obstacle) contains no point."""


class DegeneratePolytopeError(GeometryError):
    """A polytope (or obstacle) has no interior: it is flat in some direction."""


class UnboundedPolytopeError(GeometryError):
    """A polytope that must be bounded is not."""


class SeedError(GeometryError):
    """An IRIS seed cannot start a region."""


class SeedInObstacleError(SeedError):
    """The seed lies inside (or within the margin of) an obstacle."""


class SeedOutOfBoundsError(SeedError):
    """The seed lies outside the bounds of the domain."""


class ContainmentError(GeometryError):
    """A point the region must contain (``require_containment``) is excluded."""


class HeightmapError(GeometryError):
    """A heightmap is malformed (shape, resolution, all cells unknown...)."""


class SolverError(ContactMipError, RuntimeError):
    """A convex solver did not return a usable optimum (status named in the message)."""


class CertificationError(ContactMipError, RuntimeError):
    """An algorithm produced a region that fails its own independent certificate."""
