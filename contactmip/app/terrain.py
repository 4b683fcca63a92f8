"""`contactmip terrain`: ray-cast a cinder-block scene into a heightmap, classify safe cells and
segment safe regions with fitted planes (thesis 2.3, 4.1.1). Writes DIR/terrain.png and
DIR/terrain_regions.json ({"regions": [{"A", "b", "normal", "point", "seed"}, ...]},
A acting on [x, y, yaw])."""
from __future__ import annotations

import json
from pathlib import Path
import sys

import numpy as np

from contactmip.app.argtypes import bounded, positive_float, writable_dir, writable_file

from contactmip.geometry import (CINDER_BLOCK, TerrainOptions, cinderblock_scene, raycast_heightmap,
                                 terrain_regions)

# coarser cells than half a block's width (0.194 m) miss blocks: the map would look flat
MAX_RESOLUTION = 0.1
MAX_REGIONS = 100


def register(subparsers) -> None:
    p = subparsers.add_parser("terrain", help="safe terrain regions from a heightmap",
                              description=__doc__)
    p.add_argument("--scene", default="cinderblocks", choices=["cinderblocks"])
    p.add_argument("--resolution", type=bounded(float, 1e-6, MAX_RESOLUTION), default=0.05,
                   help=f"map cell size (m), at most {MAX_RESOLUTION} (half a "
                        f"{CINDER_BLOCK[1]} m block width)")
    p.add_argument("--slope-filter", default="gradient", choices=["gradient", "sobel"])
    p.add_argument("--regions", type=bounded(int, 1, MAX_REGIONS), default=10,
                   help=f"most regions to segment (1-{MAX_REGIONS})")
    p.add_argument("--foot", type=positive_float, nargs=2, metavar=("LENGTH", "WIDTH"),
                   help="foot size for (x, y, yaw) regions (default: point foot, (x, y))")
    p.add_argument("--out", type=Path, default=Path("out/terrain"))
    p.add_argument("--html", metavar="FILE.html", default=None,
                   help="also write an interactive 3-D view (opens offline in a browser)")
    p.set_defaults(func=run)


def html_view(result, path) -> Path:
    """The heightmap as a surface and each region on its plane (an (x, y, yaw) region sliced at
    its seed's yaw, as the PNG draws it)."""
    from scipy.spatial import ConvexHull

    from contactmip.geometry import Polytope
    from contactmip.viz.html import terrain_page

    polygons, seeds = [], []
    for r in result.regions:
        yaw = r.seed[2] if r.seed.size > 2 else 0.0      # a point foot's regions ignore yaw
        V = Polytope(r.A[:, :2], r.b - r.A[:, 2] * yaw).vertices
        V = V[ConvexHull(V).vertices]
        polygons.append(np.column_stack([V, r.z_at(V[:, 0], V[:, 1])]))
        seeds.append([r.seed[0], r.seed[1], float(r.z_at(r.seed[0], r.seed[1]))])
    hm = result.heightmap
    return terrain_page(path, hm.xs, hm.ys, hm.heights, polygons, seeds,
                        f"{len(result.regions)} safe terrain regions, {hm.shape[0]} x "
                        f"{hm.shape[1]} cells")


def run(args) -> int:
    from contactmip.viz.iris import plot_terrain
    out = writable_dir(args.out)
    html = writable_file(args.html) if args.html else None
    opts = TerrainOptions(slope_filter=args.slope_filter, max_regions=args.regions,
                          foot=tuple(args.foot) if args.foot else None)
    boxes, lower, upper = cinderblock_scene()
    hm = raycast_heightmap(boxes, lower, upper, args.resolution)
    result = terrain_regions(hm, opts)
    plot_terrain(out / "terrain.png", result)
    (out / "terrain_regions.json").write_text(json.dumps({"regions": [
        {"A": r.A.tolist(), "b": r.b.tolist(), "normal": r.normal.tolist(),
         "point": r.point.tolist(), "seed": r.seed.tolist()} for r in result.regions]}, indent=1))
    print(f"heightmap {hm.shape[0]} x {hm.shape[1]} cells, {result.safe.mean():.0%} safe")
    for k, r in enumerate(result.regions):
        print(f"region {k + 1}: seed {np.round(r.seed, 3).tolist()}  plane z = "
              f"{r.z_at(*r.point[:2]):.3f} at {np.round(r.point[:2], 3).tolist()}, normal "
              f"{np.round(r.normal, 3).tolist()}  cells {r.cells}")
    written = [out / "terrain.png", out / "terrain_regions.json"]
    if html:
        written.append(html_view(result, html))
    print("wrote " + ", ".join(map(str, written)))
    if not result.regions:
        print(f"contactmip terrain: no safe region: no safe cell lies {opts.min_distance} m from "
              f"every unsafe one" + (" for this foot" if args.foot else ""), file=sys.stderr)
        return 1
    return 0
