"""The thesis's UAV scenes (Figs. 3-4 to 3-8): obstacles, bounds, start and goal, and safe
regions from IRIS seeded at given points and then automatically (thesis 3.2.1).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import IrisOptions, ObstacleSet, Polytope, iris
from ..geometry.seeding import SeedingOptions, auto_seed
from ..geometry.worlds import box_vertices
from .errors import UAVError
from .trajectory import BoundaryConditions


@dataclass
class Scene:
    """A world to plan in: box bounds, convex obstacles (vertex arrays), start and goal, the
    IRIS seeds to use first, how many regions to grow, and the planner settings it calls for."""

    name: str
    lower: np.ndarray
    upper: np.ndarray
    obstacles: list[np.ndarray]
    start: np.ndarray
    goal: np.ndarray
    n_regions: int
    seeds: np.ndarray
    pieces: int = 6
    radius: float = 0.0
    regions: list[Polytope] = field(default_factory=list)
    iris_time: float = 0.0

    @property
    def dim(self) -> int:
        return self.lower.size

    @property
    def boundary(self) -> BoundaryConditions:
        return BoundaryConditions(self.start, self.goal)

    def grow_regions(self, grid_points: int = 20) -> list[Polytope]:
        """IRIS regions: seeds first (start, goal, ...), then the farthest grid point from
        obstacles and regions (thesis 3.2.1) until ``n_regions``. The configuration space of
        the robot's bounding sphere is handled by the planner (radius subtracted from b)."""
        import time
        t0 = time.perf_counter()
        obs = ObstacleSet(self.obstacles, self.dim) if self.obstacles else ObstacleSet([], self.dim)
        res = auto_seed(obs, (self.lower, self.upper),
                        SeedingOptions(max_regions=self.n_regions, grid_points=grid_points),
                        IrisOptions(), seeds=self.seeds)
        regions = list(res.regions)
        for i, seed in enumerate(self.seeds[:len(regions)]):
            if not regions[i].contains(seed):   # IRIS may grow away from a seed near an obstacle
                regions[i] = iris(obs, seed, (self.lower, self.upper),
                                  IrisOptions(require_containment=seed[None])).region
        self.regions = regions
        self.iris_time = time.perf_counter() - t0
        return self.regions

    @property
    def obstacle_polytopes(self) -> list[Polytope]:
        return [Polytope.from_vertices(V) for V in self.obstacles]


def boxes(lo_hi: list[tuple]) -> list[np.ndarray]:
    """Vertex arrays of axis-aligned boxes given as (lower, upper) pairs."""
    out = []
    for lo, hi in lo_hi:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        out.append(box_vertices(((lo + hi) / 2)[None], ((hi - lo) / 2)[None])[0])
    return out


def simple() -> Scene:
    """Fig. 3-4: a small 2-D world whose free space 4 IRIS regions (seeded at the start, the
    goal, then automatically) fill; our layout (the thesis gives no coordinates)."""
    obstacles = boxes([((3.0, 0.0), (5.0, 6.0)), ((6.5, 4.0), (10.0, 6.0))])
    return Scene("simple", np.zeros(2), np.array([10.0, 10.0]), obstacles,
                 np.array([1.0, 1.0]), np.array([9.0, 2.0]), 4,
                 np.array([[1.0, 1.0], [9.0, 2.0]]))


def random_obstacles(rng: np.random.Generator, n: int, lower, upper, keep_clear,
                     clearance: float = 0.6, size=(0.8, 2.0)) -> list[np.ndarray]:
    """n random convex polygons (hulls of 6 points in a disc of radius uniform in ``size``),
    centres uniform in the bounds, redrawn until they clear ``keep_clear`` by ``clearance``."""
    from scipy.spatial import ConvexHull
    out = []
    while len(out) < n:
        c = rng.uniform(lower, upper)
        r = rng.uniform(*size)
        ang = rng.uniform(0, 2 * np.pi, 6)
        rad = r * np.sqrt(rng.uniform(0.3, 1.0, 6))
        V = c + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
        V = V[ConvexHull(V).vertices]
        obs = ObstacleSet([V], 2)
        if all(obs.colliding(np.asarray(p, float), clearance).size == 0 for p in keep_clear):
            out.append(V)
    return out


def _counts(**counts) -> None:
    """Each name=(value, least) an integer >= least, or a UAVError naming it."""
    for name, (v, least) in counts.items():
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
            raise UAVError(f"{name} must be an integer >= {least}, got {v!r}")


def random_world(rng: np.random.Generator, n_obstacles: int = 5, n_regions: int = 7) -> Scene:
    """Figs. 3-5, 3-6: uniformly random convex obstacles in [0, 10]^2, start in the upper
    right, goal in the lower left, regions seeded at start and goal then automatically."""
    _counts(n_obstacles=(n_obstacles, 0), n_regions=(n_regions, 1))
    lower, upper = np.zeros(2), np.full(2, 10.0)
    start, goal = np.array([9.0, 9.0]), np.array([1.0, 1.0])
    obstacles = random_obstacles(rng, n_obstacles, lower, upper, [start, goal])
    return Scene(f"random-{n_obstacles}-{n_regions}", lower, upper, obstacles, start, goal,
                 n_regions, np.stack([start, goal]))


def clusters(rng: np.random.Generator, n_clusters: int = 5, per_cluster: int = 100,
             n_regions: int = 6) -> Scene:
    """Fig. 3-7: 500 small obstacles in 5 clusters (Gaussian about uniform centres)."""
    _counts(n_clusters=(n_clusters, 0), per_cluster=(per_cluster, 0), n_regions=(n_regions, 1))
    lower, upper = np.zeros(2), np.full(2, 20.0)
    start, goal = np.array([1.0, 19.0]), np.array([19.0, 1.0])
    centres = rng.uniform(3.0, 17.0, (n_clusters, 2))
    obstacles = []
    for c in centres:
        pts = c + rng.normal(scale=0.8, size=(per_cluster, 2))
        half = rng.uniform(0.05, 0.2, (per_cluster, 2))
        for V in box_vertices(pts, half):
            if min(np.abs(V - start).max(axis=1).min(), np.abs(V - goal).max(axis=1).min()) > 0.5:
                obstacles.append(V)
    return Scene("clusters", lower, upper, obstacles, start, goal, n_regions,
                 np.stack([start, goal]))


def forest(rng: np.random.Generator | None = None) -> Scene:
    """Figs. 3-1, 3-8: 6 trees (boxes) in bounds [-3,-2,0.01]..[3,13,2], bot radius 0.3,
    7 pieces, 8 regions seeded at the start, the goal and the middle (the 3-D forest demo
    of Drake's MISOSTrajectoryProblem)."""
    trees = [(-1.0, 2.0), (1.2, 3.5), (-0.5, 5.5), (1.0, 7.0), (-1.5, 8.5), (0.5, 10.0)]
    if rng is not None:   # jitter the trunks, keeping the layout
        trees = [(x + rng.uniform(-0.3, 0.3), y + rng.uniform(-0.3, 0.3)) for x, y in trees]
    obstacles = boxes([((x - 0.25, y - 0.25, 0.0), (x + 0.25, y + 0.25, 2.5)) for x, y in trees])
    lower, upper = np.array([-3.0, -2.0, 0.01]), np.array([3.0, 13.0, 2.0])
    start, goal = np.array([0.0, -1.0, 1.0]), np.array([0.0, 12.0, 1.0])
    middle = np.array([0.0, 5.5, 1.0]) if trees[2][0] < -0.0 else np.array([1.5, 5.5, 1.0])
    middle = _free_near(middle, obstacles, 0.6)
    return Scene("forest", lower, upper, obstacles, start, goal, 8,
                 np.stack([start, goal, middle]), pieces=7, radius=0.3)


def office() -> Scene:
    """Fig. 3-1: two rooms and a corridor joined by a window and a doorway; seeds at the start,
    the goal, the window and the doorway (our layout; the thesis gives no coordinates)."""
    lower, upper = np.array([0.0, 0.0, 0.0]), np.array([10.0, 6.0, 3.0])
    t = 0.2
    wall1 = [((3.0, 0.0, 0.0), (3.0 + t, 6.0, 1.0)),            # below the window
             ((3.0, 0.0, 2.2), (3.0 + t, 6.0, 3.0)),            # above it
             ((3.0, 0.0, 1.0), (3.0 + t, 2.0, 2.2)),            # left of it
             ((3.0, 3.5, 1.0), (3.0 + t, 6.0, 2.2))]            # right of it
    wall2 = [((7.0, 0.0, 0.0), (7.0 + t, 3.8, 3.0)),            # left of the door
             ((7.0, 5.2, 0.0), (7.0 + t, 6.0, 3.0)),            # right of it
             ((7.0, 3.8, 2.3), (7.0 + t, 5.2, 3.0))]            # lintel
    obstacles = boxes(wall1 + wall2)
    start, goal = np.array([1.0, 1.0, 1.5]), np.array([9.0, 1.0, 1.0])
    window, door = np.array([3.1, 2.75, 1.6]), np.array([7.1, 4.5, 1.2])
    return Scene("office", lower, upper, obstacles, start, goal, 8,
                 np.stack([start, goal, window, door]), pieces=7, radius=0.3)


def _free_near(p: np.ndarray, obstacles, clearance: float) -> np.ndarray:
    obs = ObstacleSet(obstacles, p.size)
    for dx in np.linspace(0.0, 2.5, 26):
        for s in (1.0, -1.0):
            q = p + np.array([s * dx, 0.0, 0.0])
            if not obs.colliding(q, clearance).size:
                return q
    raise UAVError(f"no free point near {p.tolist()}")


def make(name: str, rng: np.random.Generator, **kw) -> Scene:
    """A scene by CLI name: simple, random, clusters, forest, office."""
    builders = {"simple": lambda: simple(), "random": lambda: random_world(rng, **kw),
                "clusters": lambda: clusters(rng, **kw), "forest": lambda: forest(rng),
                "office": lambda: office()}
    if name not in builders:
        raise UAVError(f"unknown scene {name!r}; choose from {sorted(builders)}")
    return builders[name]()
