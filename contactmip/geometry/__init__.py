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
from .cspace import rectangle, swept_footprint, yaw_obstacles
from .heightmap import CINDER_BLOCK, Heightmap, OrientedBox, cinderblock_scene, raycast_heightmap
from .seeding import SeedingOptions, SeedingResult, SeedingStep, auto_seed
from .terrain import (TerrainOptions, TerrainRegion, TerrainResult, safe_cells,
                      terrain_regions)
from .worlds import World, WorldFileError, random_boxes, wafr

__all__ = [
    "CertificationError", "ContainmentError", "DegeneratePolytopeError", "DimensionMismatchError",
    "Ellipsoid", "EllipsoidOptions", "EmptyPolytopeError", "GeometryError", "HeightmapError",
    "IrisOptions", "IrisResult", "IterationRecord", "NonFiniteInputError", "ObstacleSet",
    "Polytope", "SeedError", "SeedInObstacleError", "SeedOutOfBoundsError", "SolverError",
    "UnboundedPolytopeError", "certify_region", "inscribed_ellipsoid", "iris",
    "rectangle", "swept_footprint", "yaw_obstacles", "CINDER_BLOCK", "OrientedBox", "Heightmap",
    "cinderblock_scene", "raycast_heightmap", "SeedingOptions", "SeedingResult", "SeedingStep",
    "auto_seed", "TerrainOptions", "TerrainRegion", "TerrainResult", "safe_cells",
    "terrain_regions", "World", "WorldFileError", "random_boxes", "wafr",
]
