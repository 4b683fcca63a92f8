"""IRIS: a large convex obstacle-free region grown from a seed (thesis 2.2.1 and 3.2.1;
Deits & Tedrake 2014, Algorithm 1).

Alternate (1) separating hyperplanes between the current ellipsoid and the obstacles
(`separation.py`) and (2) the maximum-volume ellipsoid inscribed in the resulting polytope
(`ellipsoid.py`) until the ellipsoid's volume stops growing. Every region returned is certified
obstacle-free by `certify_region` and contains its ellipsoid.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from contactmip.outcome import Check, Report

from .closest_point import closest_point_to_origin
from .ellipsoid import Ellipsoid, EllipsoidOptions, inscribed_ellipsoid
from .errors import (CertificationError, ContainmentError, DimensionMismatchError, GeometryError,
                     SeedInObstacleError, SeedOutOfBoundsError)
from .obstacles import as_obstacle_set
from .polytope import Polytope, as_finite
from .separation import separating_hyperplanes


@dataclass(frozen=True)
class IrisOptions:
    """Options of `iris`; defaults are iris-distro's (`IRISOptions`, Deits 2014) unless noted.

    iteration_limit: maximum number of hyperplane/ellipsoid alternations (iris-distro
        `iter_limit` = 100; Drake `iteration_limit` = 100).
    termination_threshold: stop when the ellipsoid volume grows by less than this fraction of
        its previous volume (iris-distro `termination_threshold` = 2e-2, relative; Drake also
        uses 2e-2 but absolute, plus a relative 1e-3).
    initial_radius: radius of the starting ball at the seed (iris-distro 1e-4; Drake 1e-2).
    starting_ellipsoid: start from this ellipsoid instead of the ball (iris-distro
        `starting_ellipsoid`, Drake `starting_ellipse`); its centre must be the seed's region.
    require_containment: points the region must contain (iris-distro `require_containment` with
        `required_containment_points`): the loop stops before accepting a polytope that would
        exclude one, keeping the previous region. If even the first polytope excludes one, the
        run fails (see `on_failure`).
    margin: every obstacle lies at least this far from the region (each separating plane is
        pulled back by it); 0 in iris-distro (Drake's `configuration_space_margin` plays this
        role only in its configuration-space variant).
    on_failure: "raise" a SeedError / ContainmentError for a seed inside an obstacle or outside
        the bounds or an unmet containment, or "flag" it in `IrisResult.status` (our addition).
    ellipsoid: settings of the inscribed-ellipsoid solves.
    """
    iteration_limit: int = 100
    termination_threshold: float = 2e-2
    initial_radius: float = 1e-4
    starting_ellipsoid: Ellipsoid | None = None
    require_containment: tuple | np.ndarray | None = None
    margin: float = 0.0
    on_failure: Literal["raise", "flag"] = "raise"
    ellipsoid: EllipsoidOptions = EllipsoidOptions()


@dataclass(frozen=True)
class IterationRecord:
    """One alternation: the new ellipsoid's volume, planes found, QPs solved, faces of the region."""
    volume: float
    planes: int
    qps: int
    faces: int


@dataclass
class IrisResult:
    """Outcome of one IRIS run; `region` and `ellipsoid` are None only for a flagged failure
    before the first region (status "seed_in_obstacle" or "seed_out_of_bounds")."""
    seed: np.ndarray
    region: Polytope | None
    ellipsoid: Ellipsoid | None
    status: Literal["ok", "seed_in_obstacle", "seed_out_of_bounds", "containment_failed"] = "ok"
    message: str = ""
    history: list[IterationRecord] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def verify(self, obstacles, margin: float = 0.0, tol: float = 1e-9) -> Report:
        """Re-check: ``ellipsoid``, the region contains its ellipsoid (value: the worst face
        excess ||C a|| + a'd - b); then one Check per obstacle, ``obstacle i``, that it lies at
        least ``margin`` from the region (``certify_region``)."""
        if self.region is None or self.ellipsoid is None:
            return Report((Check("region", False, detail=f"no region ({self.status})"),),
                          subject="IRIS region")
        excess = float(np.max(self.ellipsoid.support(self.region.A) - self.region.b,
                              initial=-np.inf))
        checks = [Check("ellipsoid", bool(excess <= tol), excess, tol,
                        "the region contains its ellipsoid")]
        clear = certify_region(self.region, obstacles, margin, tol)
        checks += [Check(f"obstacle {i}", bool(ok),
                         detail="" if ok else f"closer than the margin {margin:g}")
                   for i, ok in enumerate(clear)]
        return Report(tuple(checks), subject="IRIS region")


def as_bounds(bounds, dim: int) -> Polytope:
    """A Polytope, or a (lower, upper) pair for a box, of dimension `dim`."""
    if isinstance(bounds, Polytope):
        P = bounds
    else:
        try:
            lower, upper = bounds
        except (TypeError, ValueError) as exc:
            raise GeometryError("bounds must be a Polytope or a (lower, upper) pair") from exc
        P = Polytope.from_box(lower, upper)
    if P.dim != dim:
        raise DimensionMismatchError(f"bounds have dimension {P.dim}, the seed {dim}")
    return P


def iris(obstacles, seed, bounds, options: IrisOptions = IrisOptions()) -> IrisResult:
    """Grow a certified obstacle-free convex region around `seed` inside `bounds`.

    obstacles: ObstacleSet or a sequence of vertex arrays (k x n) / Polytopes.
    bounds: Polytope or (lower, upper); the region is its intersection with separating planes.
    """
    seed = as_finite("seed", seed, 1)
    n = seed.size
    obs = as_obstacle_set(obstacles, n)
    domain = as_bounds(bounds, n)
    required = (np.empty((0, n)) if options.require_containment is None
                else as_finite("require_containment", np.atleast_2d(options.require_containment), 2))
    if required.shape[1] != n:
        raise DimensionMismatchError(f"required points have dimension {required.shape[1]}, not {n}")

    def fail(status, error, message, region=None, ellipsoid=None, history=()):
        if options.on_failure == "raise":
            raise error(message)
        return IrisResult(seed, region, ellipsoid, status, message, list(history))

    if not domain.contains(seed):
        return fail("seed_out_of_bounds", SeedOutOfBoundsError,
                    f"seed {seed} is outside the bounds (violation {domain.violation(seed)[0]:.3g})")
    hits = obs.colliding(seed, options.margin)
    if hits.size:
        return fail("seed_in_obstacle", SeedInObstacleError,
                    f"seed {seed} lies in (or within margin {options.margin} of) obstacle(s) "
                    f"{hits[:10].tolist()}")

    # obstacles entirely beyond a face of the domain (by the margin) can never touch the region
    if len(obs):
        reach = np.einsum("okn,mn->okm", obs.vertices, domain.A).min(axis=1)
        active = np.flatnonzero(~np.any(reach >= domain.b + options.margin, axis=1))
    else:
        active = np.empty(0, dtype=int)
    V, counts = obs.vertices[active], obs.counts[active]

    E = options.starting_ellipsoid or Ellipsoid.ball(seed, options.initial_radius)
    if E.dim != n:
        raise DimensionMismatchError(f"starting ellipsoid has dimension {E.dim}, not {n}")
    volume = E.volume
    region: Polytope | None = None
    history: list[IterationRecord] = []
    for it in range(options.iteration_limit):
        planes = separating_hyperplanes(E, V, counts, options.margin)
        candidate = Polytope(np.vstack([domain.A, planes.A]), np.concatenate([domain.b, planes.b]))
        if required.size and not np.all(candidate.contains(required)):
            missed = required[~candidate.contains(required)]
            if region is None:
                return fail("containment_failed", ContainmentError,
                            f"the first region already excludes required point(s) "
                            f"{missed[:5].tolist()}", candidate, None, history)
            break
        # after the first pass the previous ellipsoid lies in the new polytope: a good frame
        frame = E if it > 0 and E.inside(candidate) else None
        E_new = inscribed_ellipsoid(candidate, options.ellipsoid, frame)
        growth = (E_new.volume - volume) / volume
        region, E, volume = candidate, E_new, E_new.volume
        history.append(IterationRecord(volume, planes.A.shape[0], planes.qps, region.n_faces))
        if growth < options.termination_threshold:
            break
    certified = certify_region(region, obs, options.margin)
    if not (np.all(certified) and E.inside(region)):
        raise CertificationError(f"IRIS region fails its certificate for obstacles "
                                 f"{np.flatnonzero(~certified)[:10].tolist()}")
    return IrisResult(seed, region, E, "ok", "", history)


def certify_region(region: Polytope, obstacles, margin: float = 0.0, tol: float = 1e-9
                   ) -> np.ndarray:
    """Per obstacle: True iff it provably lies at least `margin` (- tol) from `region`.

    First an exact sufficient test: some face a^T x <= b of the region has every vertex of the
    obstacle at a^T v >= b + margin. Obstacles without such a face get the exact distance between
    the two convex sets (closest point to the origin of the hull of all vertex differences);
    with margin 0 a zero distance (touching) counts as not certified there.
    """
    obs = as_obstacle_set(obstacles, region.dim)
    if not len(obs):
        return np.ones(0, dtype=bool)
    scale = max(1.0, float(np.abs(obs.vertices).max()))
    gap = np.einsum("okn,mn->okm", obs.vertices, region.A).min(axis=1) - region.b
    ok = np.any(gap >= margin - tol * scale, axis=1)
    if not np.all(ok):
        RV = region.vertices
        for i in np.flatnonzero(~ok):
            diff = (RV[:, None, :] - obs[i][None, :, :]).reshape(-1, region.dim)
            dist = float(np.linalg.norm(closest_point_to_origin(diff)))
            ok[i] = dist >= margin - tol * scale and dist > tol * scale
    return ok
