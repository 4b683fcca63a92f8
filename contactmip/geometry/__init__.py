"""Polytopes, ellipsoids, IRIS regions, automatic seeding and terrain maps (thesis 2.2.1, 3.2.1,
4.1.1, 4.2.1)."""
from .ellipsoid import Ellipsoid, EllipsoidOptions, inscribed_ellipsoid
from .errors import (CertificationError, ContainmentError, DegeneratePolytopeError,
                     DimensionMismatchError, EmptyPolytopeError, GeometryError, HeightmapError,
                     NonFiniteInputError, SeedError, SeedInObstacleError, SeedOutOfBoundsError,
                     SolverError, UnboundedPolytopeError)
from .iris import IrisOptions, IrisResult, IterationRecord, certify_region, iris
from .obstacles import ObstacleSet
from .polytope import Polytope

__all__ = [
    "CertificationError", "ContainmentError", "DegeneratePolytopeError", "DimensionMismatchError",
    "Ellipsoid", "EllipsoidOptions", "EmptyPolytopeError", "GeometryError", "HeightmapError",
    "IrisOptions", "IrisResult", "IterationRecord", "NonFiniteInputError", "ObstacleSet",
    "Polytope", "SeedError", "SeedInObstacleError", "SeedOutOfBoundsError", "SolverError",
    "UnboundedPolytopeError", "certify_region", "inscribed_ellipsoid", "iris",
]
