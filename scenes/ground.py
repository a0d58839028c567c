"""Where the ground of an imported site is, and a terrain for sites that have none.

The ground height is taken, in this order of trust: given (--ground-z); the site's terrain (CityJSON
TINRelief, roads, water; or a mesh that covers most of its own footprint from above); the buildings'
ground surfaces (CityJSON GroundSurface); the lowest vertices of several separate buildings that
agree within GROUND_SPREAD_M. Never from a roof: a building-only model seen from above is all roofs.
When none of these holds (a single block with no ground surface and no terrain) the import is
refused with a line that names --ground-z.

A site without terrain gets one: a triangulated surface through the buildings' lowest points and a
border TERRAIN_MARGIN_M beyond them, so that the ground under the flight exists in the GT and the
proxies (recorded in scene.json).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import trimesh

from scenes.source import TERRAIN_CLASSES, Part, Source
from sgpg.errors import InputError

log = logging.getLogger(__name__)

GROUND_SPREAD_M = 1.0          # building bases further apart than this do not make a trusted ground
COVERAGE_FOR_TERRAIN = 0.8     # a mesh seen from above covering this share of its footprint, and
LOW_SHARE_FOR_TERRAIN = 0.2    # showing this share of it within LOW_BAND_M of its lowest point, has terrain
LOW_BAND_M = 3.0


@dataclass(frozen=True)
class Ground:
    z: float                   # source coordinates (file units, scaled to metres)
    method: str
    spread_m: float = 0.0

    def describe(self) -> dict:
        return {"z_source": self.z, "method": self.method, "spread_m": self.spread_m}


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    c = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(c, 0.5 * c[-1])])


def _surface_median(parts: list[Part]) -> float:
    tri = np.concatenate([p.vertices[p.faces] for p in parts])
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1) / 2
    return _weighted_median(tri[:, :, 2].mean(axis=1), area + 1e-12)


def _mesh_terrain(mesh: trimesh.Trimesh, cell: float = 1.0) -> float | None:
    """The ground of a mesh that has terrain (the 5th percentile of its top surface), else None. A mesh
    has terrain when, seen from above, it covers most of its footprint and a good share of what is
    seen lies near its lowest point: a lone building covers its footprint too, but with its roof."""
    from sgpg.geometry.raycast import Raycaster

    lo, hi = mesh.bounds
    gx, gy = np.meshgrid(np.arange(lo[0] + cell / 2, hi[0], cell), np.arange(lo[1] + cell / 2, hi[1], cell))
    if gx.size == 0:
        return None
    z = Raycaster(mesh).heights(gx, gy)
    seen = z[np.isfinite(z)]
    if len(seen) < COVERAGE_FOR_TERRAIN * z.size or (seen <= lo[2] + LOW_BAND_M).mean() < LOW_SHARE_FOR_TERRAIN:
        return None
    return float(np.percentile(seen, 5))


def _components(src: Source) -> dict[str, np.ndarray]:
    """Lowest z of each separate object (CityJSON object, or connected mesh component)."""
    if src.semantics:
        return {k: np.concatenate([p.vertices for p in v])[:, 2].min() for k, v in src.objects().items()}
    mesh = trimesh.util.concatenate([p.mesh() for p in src.parts])
    mesh.merge_vertices(digits_vertex=3)            # roofs written apart from their walls join them again
    parts = mesh.split(only_watertight=False)
    return {str(i): float(m.vertices[:, 2].min()) for i, m in enumerate(parts) if m.area > 1.0}


def find_ground(src: Source, override: float | None, path) -> Ground:
    if override is not None:
        return Ground(float(override), "given (--ground-z)")
    terrain = [p for p in src.parts if p.semantic in TERRAIN_CLASSES]
    if terrain:
        return Ground(_surface_median(terrain), "the site's terrain (area-weighted median)")
    if not src.semantics:
        z = _mesh_terrain(trimesh.util.concatenate([p.mesh() for p in src.parts]))
        if z is not None:
            return Ground(z, "the mesh's terrain (5th percentile of its top surface)")
    grounds = [p for p in src.parts if p.semantic == "ground"]
    if grounds:
        z = np.concatenate([p.vertices[:, 2] for p in grounds])
        g = Ground(_surface_median(grounds), f"the buildings' {len(grounds)} ground surfaces", float(np.ptp(z)))
        if g.spread_m > GROUND_SPREAD_M:
            log.warning("%s: the %d ground surfaces span %.1f m (the lowest %.2f m below the ground taken, their "
                        "area-weighted median): the site is not flat; give --ground-z if the take-off spot is "
                        "elsewhere", path, len(grounds), g.spread_m, g.z - float(z.min()))
        return g
    lows = np.array(list(_components(src).values()))
    if len(lows) >= 2 and np.ptp(lows) <= GROUND_SPREAD_M:
        return Ground(float(np.median(lows)), f"the lowest vertices of {len(lows)} separate buildings", float(np.ptp(lows)))
    why = ("one block" if len(lows) < 2 else f"{len(lows)} buildings whose bases differ by {np.ptp(lows):.1f} m")
    raise InputError(f"{path}: cannot tell where the ground is ({why}, no terrain, no ground surfaces); give "
                     f"--ground-z H, the ground height in the file's coordinates")


def add_terrain(parts: list[Part], ground_z: float, margin: float, step: float = 10.0) -> Part:
    """A terrain through the buildings' lowest points and a border `margin` beyond them (scene frame)."""
    from scipy.spatial import Delaunay, cKDTree

    verts = np.concatenate([p.vertices for p in parts])
    base = []
    by_object: dict[str, list[Part]] = {}
    for p in parts:
        by_object.setdefault(p.obj, []).append(p)
    for group in by_object.values():              # an object's lowest points (walls' feet, not a roof part's eaves)
        v = np.concatenate([p.vertices for p in group])
        base.append(v[v[:, 2] <= v[:, 2].min() + 0.3])
    base = np.unique(np.round(np.concatenate(base), 3), axis=0)
    lo, hi = verts[:, :2].min(axis=0) - margin, verts[:, :2].max(axis=0) + margin
    xs, ys = np.arange(lo[0], hi[0] + 1e-9, step), np.arange(lo[1], hi[1] + 1e-9, step)
    ring = np.concatenate([np.c_[xs, np.full(len(xs), lo[1])], np.c_[xs, np.full(len(xs), hi[1])],
                           np.c_[np.full(len(ys), lo[0]), ys], np.c_[np.full(len(ys), hi[0]), ys],
                           [[hi[0], hi[1]]]])
    _, nearest = cKDTree(base[:, :2]).query(ring)
    ring3 = np.c_[ring, np.minimum(base[nearest, 2], ground_z)]
    pts = np.unique(np.concatenate([base, ring3]), axis=0)
    tri = Delaunay(pts[:, :2]).simplices
    # upward normals
    a, b, c = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    flip = np.cross(b - a, c - a)[:, 2] < 0
    tri[flip] = tri[flip][:, ::-1]
    return Part(pts, tri, "terrain", "terrain", kind="ground")
