"""`contactmip terrain`: ray-cast a cinder-block scene into a heightmap, classify safe cells and
segment safe regions with fitted planes (thesis 2.3, 4.1.1). Writes DIR/terrain.png and
DIR/terrain_regions.json ({"regions": [{"A", "b", "normal", "point", "seed"}, ...]},
A acting on [x, y, yaw])."""
from __future__ import annotations

import json
from pathlib import Path
import sys

import numpy as np

from contactmip.app.argtypes import bounded, positive_float, writable_dir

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
    p.set_defaults(func=run)


def run(args) -> int:
    from contactmip.viz.iris import plot_terrain
    out = writable_dir(args.out)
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
    print(f"wrote {out / 'terrain.png'} and {out / 'terrain_regions.json'}")
    if not result.regions:
        print(f"contactmip terrain: no safe region: no safe cell lies {opts.min_distance} m from "
              f"every unsafe one" + (" for this foot" if args.foot else ""), file=sys.stderr)
        return 1
    return 0
