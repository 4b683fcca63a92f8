"""Polytopes, ellipsoids, IRIS regions, automatic seeding and terrain maps (thesis 2.2.1, 3.2.1,
4.1.1, 4.2.1).

``polytope`` (H-form ``A x <= b`` with unit rows, eq. 2.1), ``ellipsoid`` and ``mvie`` (the
maximum-volume inscribed ellipsoid of IRIS's second step), ``separation`` and
``closest_point`` (its first step, the separating planes), ``iris`` (the loop of thesis 2.2.1 /
3.2.1, Deits & Tedrake 2014 Algorithm 1, with ``certify_region``), ``seeding`` (automatic seeds,
thesis 3.2.1, Fig. 3-4), ``cspace`` ((x, y, yaw) obstacles of a footprint, 2.3, Fig. 2-7),
``heightmap`` and ``terrain`` (ray-cast heightmaps, safe cells and terrain regions, 2.3, 4.1.1),
``batch`` (overlaps and bounding boxes of many polytopes in one LP), ``obstacles`` and
``worlds`` (obstacle sets, generated worlds and the JSON map format), ``lp`` (Clarabel helpers).
Options (``IrisOptions``, ``EllipsoidOptions``, ``SeedingOptions``, ``TerrainOptions``) and the
worlds may change here alone; ``Polytope`` and ``Ellipsoid`` are read by footsteps and uav, and
``iris``'s signature by their scenes.
"""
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
