"""Import a user's site (a CityJSON city model or a mesh file) as the ground truth of a scene.

read (scenes.cityjson / scenes.meshfile, in the file's own coordinates, float64) -> find the ground
(scenes.ground: never a roof) -> the scene frame (scenes.georef: through pyproj when there is a
CRS) -> a terrain where the site has none -> the objects of the 2.5D proxies from a height map
(cells more than `min_height` above the ground, grouped into connected regions of at least
`min_area` m^2, outlined so that the outline covers every cell, and extruded). Surfaces keep their
semantic class, which picks the procedural material (walls, roofs, ground, terrain, roads); a
mesh's own textures are kept (scenes.atlas) unless --retexture.
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
import scipy.ndimage
import trimesh
from shapely.geometry import Polygon, box

from scenes.georef import make_georef
from scenes.ground import add_terrain, find_ground
from scenes.model import SceneObject, SceneSpec
from scenes.source import SEMANTICS, TERRAIN_CLASSES, Part, Source
from sgpg.constants import MAX_SCENE_EXTENT_M, MIN_SCENE_EXTENT_M
from sgpg.errors import InputError
from sgpg.geometry.raycast import Raycaster
from sgpg.plan.limits import check_grid
from sgpg.site.proxy import UNIT_SCALE, clean_mesh

log = logging.getLogger(__name__)

FLAT_ROOF_COS = 0.985          # roof faces flatter than about 10 deg are textured as flat roofs


def height_map(mesh: trimesh.Trimesh, cell: float) -> tuple[np.ndarray, tuple[float, float]]:
    """(rows, cols) highest surface z per cell centre (NaN where nothing is hit), and the grid origin."""
    lo, hi = mesh.bounds
    gx, gy = np.meshgrid(np.arange(lo[0] + cell / 2, hi[0], cell), np.arange(lo[1] + cell / 2, hi[1], cell))
    return Raycaster(mesh).heights(gx, gy), (lo[0], lo[1])


def _outline(region: np.ndarray, x0: float, y0: float, cell: float) -> Polygon | None:
    """A polygon (courtyards kept as holes) covering every cell of a connected region."""
    contours, hierarchy = cv2.findContours(region.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    if hierarchy is None:
        return None

    def ring(c):
        c = c.reshape(-1, 2).astype(float)
        return np.c_[x0 + (c[:, 0] + 0.5) * cell, y0 + (c[:, 1] + 0.5) * cell]

    outer = max((k for k in range(len(contours)) if hierarchy[0][k][3] < 0), key=lambda k: cv2.contourArea(contours[k]))
    if len(contours[outer]) < 3:
        return None
    holes = [ring(contours[k]) for k in range(len(contours)) if hierarchy[0][k][3] == outer and len(contours[k]) >= 3]
    # boundary-cell centres -> the cells' union: half a cell out (holes shrink), simplified, then grown by
    # the simplification tolerance so that simplifying never cuts a corner off
    poly = Polygon(ring(contours[outer]), holes).buffer(cell / 2, join_style=2)
    poly = poly.simplify(cell / 2, preserve_topology=True).buffer(cell / 2, join_style=2)
    if not isinstance(poly, Polygon):
        poly = max(getattr(poly, "geoms", []), key=lambda g: g.area, default=None)
    return poly if poly is not None and not poly.is_empty else None


def top_grid(mesh: trimesh.Trimesh, cell: float) -> tuple[np.ndarray, tuple[float, float]]:
    """(rows, cols) highest point of the mesh in each cell (the SDSM's rule, so that heights are never
    under-estimated), at least 0, and the grid origin."""
    from sgpg.site.rasterise import max_height_grid

    lo, hi = mesh.bounds
    shape = tuple(np.maximum(np.ceil((hi[:2] - lo[:2]) / cell).astype(int), 1)[::-1])
    return max_height_grid(np.asarray(mesh.triangles), lo[:2], cell, shape, 0.0), (lo[0], lo[1])


def detect_objects(mesh: trimesh.Trimesh, cell: float = 0.5, min_height: float = 2.0,
                   min_area: float = 10.0) -> list[SceneObject]:
    z, (x0, y0) = top_grid(mesh, cell)
    mask = z > min_height
    labels, n = scipy.ndimage.label(mask)
    objects = []
    for k in range(1, n + 1):
        region = labels == k
        if region.sum() * cell * cell < min_area:
            continue
        poly = _outline(region, x0, y0, cell)
        if poly is None:
            continue
        heights = z[region]
        objects.append(SceneObject(f"object_{len(objects):03d}", "building", poly, float(heights.max()),
                                   float(np.percentile(heights, 90)), parts=[]))
    log.info("detected %d objects above %.1f m", len(objects), min_height)
    return objects


def read_source(path: Path, units: str, bbox, lod, reach: float = 0.0) -> Source:
    from scenes.cityjson import read_cityjson
    from scenes.meshfile import read_mesh_source

    path = Path(path)
    if path.suffix.lower() in (".json", ".jsonl"):                # CityJSON, or CityJSONSeq (.city.jsonl)
        if units != "m":
            raise InputError("--units applies to mesh files; CityJSON coordinates are in their CRS's units")
        return read_cityjson(path, bbox, lod, reach)
    if lod is not None:
        raise InputError("--lod applies to CityJSON files only")
    return read_mesh_source(path, units, bbox, reach)


def _check_size(parts: list[Part], path: Path, size_check: bool) -> None:
    v = np.concatenate([p.vertices for p in parts])
    extent = float(np.ptp(v, axis=0).max())
    if size_check and extent > MAX_SCENE_EXTENT_M:
        raise InputError(f"{path} spans {extent:,.0f} m; that looks like millimetres or centimetres (pass --units "
                         f"mm|cm, or --no-size-check)")
    if size_check and extent < MIN_SCENE_EXTENT_M:
        raise InputError(f"{path} spans only {extent:.4g} m; that looks like kilometres (pass --units km, or "
                         f"--no-size-check)")
    check_grid(np.ptp(v[:, :2], axis=0), 0.5, f"{path}: the height map", not size_check, "--no-size-check")


def _materials(part: Part) -> list[tuple[trimesh.Trimesh, str]]:
    """The part as (mesh, material) pieces: roofs split into flat and pitched."""
    mesh = part.mesh()
    if part.semantic != "roof":
        return [(mesh, SEMANTICS.get(part.semantic, "generic"))]
    flat = np.abs(mesh.face_normals[:, 2]) >= FLAT_ROOF_COS
    out = []
    for sel, mat in ((flat, "roof_flat"), (~flat, "roof_tile")):
        if sel.any():
            m = mesh.copy()
            m.update_faces(sel)
            m.remove_unreferenced_vertices()
            out.append((m, mat))
    return out


def _gt_parts(parts: list[Part], retexture: bool) -> list[tuple[trimesh.Trimesh, str]]:
    """(mesh, material) of every part; each mesh's metadata["kind"] is its part's (for the deficits by kind)."""
    out = []
    for p in parts:
        n = len(out)
        out += _gt_pieces(p, retexture)
        for m, _ in out[n:]:
            m.metadata["kind"] = p.kind
    return out


def _gt_pieces(p: Part, retexture: bool) -> list[tuple[trimesh.Trimesh, str]]:
    if p.image is None or retexture:
        return _materials(p)
    from PIL import Image
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import SimpleMaterial

    m = p.mesh()
    m.visual = TextureVisuals(uv=p.uv, material=SimpleMaterial(image=Image.fromarray(p.image)))
    return [(m, "own")]


def spec_from_file(path: Path, cfg, name: str | None = None) -> SceneSpec:
    """The SceneSpec of a site file; cfg: scenes.config.SceneConfig."""
    path = Path(path)
    scale = UNIT_SCALE[cfg.units]
    src = read_source(path, cfg.units, cfg.bbox, cfg.lod, cfg.reach_m)
    _check_size(src.parts, path, cfg.size_check)
    ground = find_ground(src, None if cfg.ground_z is None else cfg.ground_z * scale, path)
    crs = cfg.crs or src.crs
    v = src.vertices()
    centre = (v[:, :2].min(axis=0) + v[:, :2].max(axis=0)) / 2
    geo = make_georef(crs, cfg.origin, centre, ground.z, cfg.origin_height)
    parts = [Part(geo.to_enu(p.vertices), p.faces, p.semantic, p.obj, p.uv, p.image, p.target, p.kind)
             for p in src.parts]
    info = {"source": path.name, "source_format": "CityJSON" if src.semantics else path.suffix.lower().lstrip("."),
            "units": cfg.units, "ground": ground.describe(), "notes": list(src.notes)} | geo.describe()
    if not src.has_terrain and not (not src.semantics and ground.method.startswith("the mesh's terrain")):
        parts.append(add_terrain(parts, 0.0, cfg.terrain_margin_m))
        info["terrain"] = {"added": True, "margin_m": cfg.terrain_margin_m,
                           "how": "triangulated through the buildings' lowest points and a border beyond them"}
    else:
        info["terrain"] = {"added": False}
    spec = _spec(parts, geo, cfg, info, name or src.name)
    if cfg.bbox is not None:
        spec.area = cut_area(parts, geo, [b * scale for b in cfg.bbox], cfg.reach_m, ground.z)
        info["bbox"] = {"given": list(cfg.bbox), "reach_m": cfg.reach_m,
                        "objects": len({p.obj for p in src.parts if p.target}),
                        "obstacles": len({p.obj for p in src.parts if not p.target})}
    return spec


def cut_area(parts: list[Part], geo, bbox, reach: float, ground_z: float) -> dict:
    """scene.json "area" of a --bbox cut (ENU): `targets`, the rectangle of the box and every target structure
    (what is planned for and scored), and `imported`, the box grown by the reach as a polygon (inside it every
    obstacle is known; the flight must stay in it)."""
    def corners(b):
        xy = np.array([[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]], float)
        return geo.to_enu(np.c_[xy, np.full(4, ground_z)])[:, :2]

    box_enu = corners(bbox)
    held = [p.vertices[:, :2] for p in parts if p.target and p.semantic not in TERRAIN_CLASSES]
    pts = np.vstack([box_enu] + held)
    grown = (bbox[0] - reach, bbox[1] - reach, bbox[2] + reach, bbox[3] + reach)
    return {"targets": {"min": pts.min(axis=0).tolist(), "max": pts.max(axis=0).tolist()},
            "imported": corners(grown).tolist(), "reach_m": float(reach)}


def _spec(parts: list[Part], geo, cfg, info: dict, name: str) -> SceneSpec:
    gt = _gt_parts(parts, cfg.retexture)
    whole = clean_mesh(trimesh.util.concatenate([m for m, _ in gt]), "imported site")
    buildings = [p for p in parts if p.semantic not in TERRAIN_CLASSES]
    lo, hi = whole.bounds
    spec = SceneSpec(name, cfg.seed, geo.origin, (lo[0], lo[1], hi[0], hi[1]), has_ground=False,
                     offset=tuple(float(x) for x in geo.offset))
    spec.import_info = info
    gt_obj = SceneObject("imported", "imported", box(lo[0], lo[1], hi[0], hi[1]), float(hi[2]), float(hi[2]),
                         parts=gt, in_2p5d=False)
    solid = trimesh.util.concatenate([p.mesh() for p in buildings]) if buildings else whole
    spec.objects = [gt_obj] + detect_objects(trimesh.util.concatenate([solid, _flat_ground(lo, hi)]))
    return spec


def _flat_ground(lo, hi) -> trimesh.Trimesh:
    """A ground sheet at z = 0 under the buildings, for the height map of the 2.5D objects only."""
    return trimesh.Trimesh([[lo[0], lo[1], 0], [hi[0], lo[1], 0], [hi[0], hi[1], 0], [lo[0], hi[1], 0]],
                           [[0, 1, 2], [0, 2, 3]], process=False)
