"""The in-memory description of a ground-truth scene: objects with GT parts and 2.5D outlines."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
import trimesh
from shapely.geometry import Polygon
from shapely.geometry import box as shapely_box

from scenes import geometry as geo


@dataclass
class SceneObject:
    id: str
    kind: str                               # building | bridge | tree | detail
    footprint: Polygon                      # XY outline, world ENU
    z_max: float                            # highest point (box proxy height)
    roof_z: float                           # main roof height without small details (coarse proxy)
    parts: list[tuple[trimesh.Trimesh, str]] = field(default_factory=list)   # GT meshes, material names
    ground_cut: Polygon | None = None       # ground hidden under the object (left out of the GT)
    in_2p5d: bool = True                    # appears in the box and coarse proxies
    blob: trimesh.Trimesh | None = None     # coarse stand-in for the inter proxy (trees)

    def describe(self) -> dict:
        return {"id": self.id, "kind": self.kind, "z_max": round(self.z_max, 3), "roof_z": round(self.roof_z, 3),
                "footprint": np.round(np.asarray(self.footprint.exterior.coords)[:-1], 3).tolist(),
                "footprint_area_m2": round(self.footprint.area, 2), "in_2p5d": self.in_2p5d}


@dataclass
class SceneSpec:
    name: str
    seed: int
    origin: tuple[float, float, float] | None   # lat, lon (deg), height (m) of ENU (0, 0, 0); None: unknown
    bounds: tuple[float, float, float, float]   # xmin, ymin, xmax, ymax of the ground, metres
    objects: list[SceneObject] = field(default_factory=list)
    ground_zones: list[tuple[Polygon, str]] = field(default_factory=list)   # later zones win
    ground_material: str = "grass"
    tile_m: float = 40.0                    # ground is cut in tiles so each fits one texture chart
    texture_scale: float = 1.0              # >1 for planning-only scenes: coarser texels
    has_ground: bool = True                 # False for imported meshes, which carry their own ground
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)   # added to imported coordinates to get these
    import_info: dict = field(default_factory=dict)        # how an imported site was read (scene.json "import")
    area: dict | None = None                # a --bbox cut's target and imported areas (scene.json "area")

    @property
    def ground_polygon(self) -> Polygon:
        return shapely_box(*self.bounds)

    def ground_cuts(self) -> Polygon:
        cuts = [o.ground_cut for o in self.objects if o.ground_cut is not None]
        return shapely.union_all(cuts) if cuts else Polygon()


def ground_pieces(spec: SceneSpec) -> list[tuple[trimesh.Trimesh, str]]:
    """The visible ground as flat tiles at z=0, one mesh per tile and material zone."""
    if not spec.has_ground:
        return []
    xmin, ymin, xmax, ymax = spec.bounds
    cuts = spec.ground_cuts()
    pieces = []
    for x0 in np.arange(xmin, xmax, spec.tile_m):
        for y0 in np.arange(ymin, ymax, spec.tile_m):
            remaining = shapely_box(x0, y0, min(x0 + spec.tile_m, xmax), min(y0 + spec.tile_m, ymax))
            remaining = remaining.difference(cuts)
            for zone, material in list(reversed(spec.ground_zones)) + [(None, spec.ground_material)]:
                piece = remaining if zone is None else remaining.intersection(zone)
                if zone is not None:
                    remaining = remaining.difference(zone)
                for poly in _polygons(piece):
                    if poly.area > 1e-4:
                        pieces.append((geo.cap(poly, 0.0), material))
    return pieces


def _polygons(geom) -> list[Polygon]:
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)]
