"""CityJSON (v1.0 to 2.0) as a `Source`: every surface of every city object, triangulated, with its
semantic class.

cjio (the CityJSON project's own library) reads the file (refusing duplicate object ids), upgrades
v1.0/v1.1 to v2.0, applies the `transform` and triangulates each polygon with its holes (mapbox-earcut,
through cjio). A bounding box is cut here, not by cjio (whose rule keeps the objects whose centroid lies
inside: a building reaching into the box was left out, a land-use polygon centred in it stretched the site
far beyond): every object whose extent reaches into the box is kept with its parents and their children (a
Building with all its BuildingParts) as a target; every other object reaching into the box grown by `reach`
is kept, with its family, as an obstacle (Part.target False: flown around, never planned for or scored);
the surfaces of objects that are not structures (terrain, land use, roads, water, vegetation covers) are
clipped to the grown box.
Walking the geometry (MultiSurface, CompositeSurface, Solid, MultiSolid, CompositeSolid and
GeometryInstance templates) with its semantics is done here: cjio 0.10 offers no object model for it.

Importing cjio.cityjson replaces the json module's float encoder process-wide (six decimals, no C
encoder), which would truncate every latitude in our mission files; `_cjio()` imports it and puts
the standard encoder back.
"""

from __future__ import annotations

import io
import logging
from pathlib import Path

import numpy as np

from scenes.source import Part, Source
from sgpg.errors import InputError
from sgpg.site.sniff import sniff

log = logging.getLogger(__name__)

SURFACE_CLASS = {"RoofSurface": "roof", "WallSurface": "wall", "GroundSurface": "ground",
                 "OuterCeilingSurface": "wall", "OuterFloorSurface": "roof", "Window": "wall", "Door": "wall",
                 "TrafficArea": "road", "AuxiliaryTrafficArea": "road", "TransportationMarking": "road",
                 "TransportationHole": "road", "WaterSurface": "water", "WaterGroundSurface": "water",
                 "ClosureSurface": None, "WaterClosureSurface": None}
OBJECT_CLASS = {"TINRelief": "terrain", "LandUse": "terrain", "Road": "road", "Railway": "road",
                "TransportSquare": "road", "Waterway": "water", "WaterBody": "water", "PlantCover": "vegetation",
                "SolitaryVegetationObject": "vegetation"}


GROUND_TYPES = {"TINRelief", "LandUse", "Road", "Railway", "TransportSquare", "Waterway", "WaterBody"}


def object_kind(city_type: str) -> str:
    """The obstacle class of a CityJSON object type (Part.kind)."""
    if city_type.startswith("Building"):
        return "building"
    if city_type.startswith("Bridge"):
        return "bridge"
    if city_type in ("PlantCover", "SolitaryVegetationObject"):
        return "vegetation"
    return "ground" if city_type in GROUND_TYPES else "other"


def _cjio():
    """cjio.cityjson, imported without leaving its json-encoder patch behind."""
    import json.encoder as enc

    saved = enc.c_make_encoder, enc.__dict__.get("float")
    from cjio import cityjson

    enc.c_make_encoder = saved[0]
    if saved[1] is None:
        enc.__dict__.pop("float", None)
    else:
        enc.float = saved[1]
    return cityjson


def _shifted(boundaries, offset: int):
    """Vertex indices of nested CityJSON boundaries, shifted by offset."""
    if isinstance(boundaries, list):
        return [_shifted(b, offset) for b in boundaries]
    return boundaries + offset if isinstance(boundaries, int) else boundaries


def _from_seq(path: Path) -> dict:
    """A CityJSONSeq file (.city.jsonl: a CityJSON header line, then one CityJSONFeature a line, each with its
    own vertices) as one CityJSON document, the features' vertex indices shifted onto one vertex list."""
    import json

    doc, verts = None, []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except ValueError as exc:
                raise InputError(f"{path}: line {n} is not JSON ({exc})") from None
            if doc is None:
                if obj.get("type") != "CityJSON":
                    raise InputError(f"{path}: the first line of a CityJSONSeq must be its CityJSON header")
                doc = {**obj, "CityObjects": dict(obj.get("CityObjects") or {})}
                verts = list(obj.get("vertices") or [])
                continue
            if obj.get("type") != "CityJSONFeature":
                raise InputError(f"{path}: line {n} is a {obj.get('type')!r}, not a CityJSONFeature")
            offset = len(verts)
            verts += obj.get("vertices") or []
            for oid, city_object in (obj.get("CityObjects") or {}).items():
                for g in city_object.get("geometry", []):
                    g["boundaries"] = _shifted(g.get("boundaries", []), offset)
                doc["CityObjects"][oid] = city_object
    if doc is None:
        raise InputError(f"{path} is empty")
    doc["vertices"] = verts
    return doc


class _Named(io.StringIO):
    """Text in memory with a file name, for readers that want one."""


def _load(path: Path):
    import json

    cityjson = _cjio()
    sniff(path)
    try:
        if path.suffix.lower() == ".jsonl":
            text = _Named(json.dumps(_from_seq(path)))
            text.name = str(path)                            # cjio's reader records its file's name
            cm = cityjson.reader(text)
        else:
            with open(path) as f:
                cm = cityjson.reader(f)
    except (ValueError, UnicodeDecodeError) as exc:          # cjio raises ValueError for non-CityJSON and bad JSON
        raise InputError(f"{path} is not a readable CityJSON file: {str(exc).splitlines()[0][:160]}") from None
    version = str(cm.get_version())
    if version not in ("1.0", "1.1", "2.0"):
        raise InputError(f"{path}: CityJSON version {version} is not supported (1.0 to 2.0)")
    if version != "2.0":
        ok, why = cm.upgrade_version("2.0", 3)
        if not ok:
            raise InputError(f"{path}: cannot upgrade CityJSON {version} to 2.0: {why}")
    return cm, version


def _crs(cm) -> str | None:
    ref = (cm.j.get("metadata") or {}).get("referenceSystem")
    return str(ref) if ref else None


CLIP_MARGIN_M = 20.0          # ground-like surfaces are kept at least this far around a --bbox (and to its reach)
CLIPPED = {"terrain", "road", "water", "vegetation"}      # OBJECT_CLASS values of objects that are not structures


def grow(box, by: float) -> tuple[float, float, float, float]:
    """(x0, y0, x1, y1) grown by `by` on every side."""
    return (box[0] - by, box[1] - by, box[2] + by, box[3] + by)


def _indices(boundaries) -> list[int]:
    out: list[int] = []
    stack = [boundaries]
    while stack:
        b = stack.pop()
        if isinstance(b, list):
            stack.extend(b)
        elif isinstance(b, int):
            out.append(b)
    return out


def _reaches(obj: dict, xy: np.ndarray, box) -> bool:
    """Whether an object's vertices' extent overlaps the box (x0, y0, x1, y1)."""
    idx = [i for g in obj.get("geometry", []) for i in _indices(g.get("boundaries", []))]
    if not idx:
        return False
    p = xy[np.asarray(idx)]
    lo, hi = p.min(axis=0), p.max(axis=0)
    return bool(lo[0] <= box[2] and hi[0] >= box[0] and lo[1] <= box[3] and hi[1] >= box[1])


GROUP = "CityObjectGroup"       # a thematic collection (a block, a campus): not a structure, never a family


def _parents(objects: dict, oid: str) -> list[str]:
    return [p for p in objects[oid].get("parents", []) if p in objects and objects[p].get("type") != GROUP]


def _root(objects: dict, oid: str) -> str:
    """The structure an object belongs to: its top parent that is not a group (a Building of a BuildingPart)."""
    seen = {oid}
    while (up := _parents(objects, oid)) and up[0] not in seen:
        oid = up[0]
        seen.add(oid)
    return oid


def _family(objects: dict, chosen: set[str]) -> set[str]:
    """The chosen objects with their parents, and every descendant of those (ids present in the file); groups'
    members are not family: a group reaching in does not bring the whole group."""
    out = {oid for oid in chosen if objects[oid].get("type") != GROUP}
    for oid in list(out):
        out.add(_root(objects, oid))
    todo = list(out)
    while todo:
        for c in objects[todo.pop()].get("children", []):
            if c in objects and c not in out:
                out.add(c)
                todo.append(c)
    return out


def _subset(cm, bbox, reach: float, path: Path):
    """The objects of `cm` that reach into bbox (targets) or into bbox grown by reach (obstacles), with their
    families (cjio's model, changed in place), and the ids kept as obstacles."""
    xyz = np.array(cm.j["vertices"], float).reshape(-1, 3)
    if "transform" in cm.j:
        t = cm.j["transform"]
        xyz = xyz * t["scale"] + t["translate"]
    objects = cm.j["CityObjects"]
    chosen = {oid for oid, o in objects.items() if _reaches(o, xyz[:, :2], bbox)}
    if not chosen:
        lo, hi = xyz.min(axis=0), xyz.max(axis=0)
        raise InputError(f"{path}: no city objects in --bbox {','.join(f'{v:g}' for v in bbox)} (the data spans "
                         f"{lo[0]:.0f},{lo[1]:.0f},{hi[0]:.0f},{hi[1]:.0f} in the file's CRS)")
    keep = _family(objects, chosen)
    grown = grow(bbox, reach)
    near = {oid for oid, o in objects.items() if oid not in keep and _reaches(o, xyz[:, :2], grown)}
    obstacles = _family(objects, near) - keep if near else set()
    log.info("--bbox: %d of %d city objects reach into it (%d with their parents and parts), %d more within %g m "
             "kept as obstacles", len(chosen), len(objects), len(keep), len(obstacles), reach)
    cm.j["CityObjects"] = {oid: objects[oid] for oid in objects if oid in keep or oid in obstacles}
    return cm, obstacles


def _clip(part: Part, box) -> Part | None:
    """A ground-like part cut to the box (None when nothing is left)."""
    import trimesh

    m = trimesh.Trimesh(part.vertices, part.faces, process=False)
    x0, y0, x1, y1 = box
    for normal, origin in (([1, 0, 0], [x0, 0, 0]), ([-1, 0, 0], [x1, 0, 0]), ([0, 1, 0], [0, y0, 0]),
                           ([0, -1, 0], [0, y1, 0])):
        if len(m.faces) == 0:
            return None
        m = trimesh.intersections.slice_mesh_plane(m, normal, origin)
    if len(m.faces) == 0:
        return None
    return Part(np.asarray(m.vertices), np.asarray(m.faces), part.semantic, part.obj, target=part.target, kind=part.kind)


def _lod_of(g) -> float:
    try:
        return float(g.get("lod", 0))
    except (TypeError, ValueError):
        return 0.0


def _pick_geometry(obj: dict, lod: str | None) -> list[dict]:
    """The geometries of an object at the asked LoD (default: its highest)."""
    geoms = [g for g in obj.get("geometry", []) if g.get("type") != "MultiPoint" and g.get("type") != "MultiLineString"]
    if not geoms:
        return []
    if lod is not None:                   # "1.2" is LoD 1.2 alone; "2" is LoD 2 and every LoD 2.x
        want = str(lod)
        if "." in want:
            return [g for g in geoms if str(g.get("lod", "")) == want]
        return [g for g in geoms if str(g.get("lod", "")).split(".")[0] == want]
    best = max(_lod_of(g) for g in geoms)
    return [g for g in geoms if _lod_of(g) == best]


def _surfaces(boundaries, values, depth: int):
    """(surface rings, semantic index or None) of nested boundaries; depth 0 = a list of surfaces."""
    if depth == 0:
        for k, surface in enumerate(boundaries):
            yield surface, (values[k] if isinstance(values, list) and k < len(values) else None)
        return
    for k, sub in enumerate(boundaries):
        yield from _surfaces(sub, values[k] if isinstance(values, list) and k < len(values) else None, depth - 1)


DEPTH = {"MultiSurface": 0, "CompositeSurface": 0, "Solid": 1, "MultiSolid": 2, "CompositeSolid": 2}


def _template(cm, g: dict, vnp: np.ndarray):
    """A GeometryInstance as (geometry, vertices): the template placed at its reference point."""
    tmpl = cm.j.get("geometry-templates") or {}
    tg = tmpl["templates"][g["template"]]
    tv = np.array(tmpl["vertices-templates"], float).reshape(-1, 3)
    M = np.array(g["transformationMatrix"], float).reshape(4, 4)
    ref = vnp[g["boundaries"][0]]
    placed = (np.c_[tv, np.ones(len(tv))] @ M.T)[:, :3] + ref
    return tg, placed


def _triangles(cm, g: dict, vnp: np.ndarray, default_class: str) -> dict[str, list]:
    """{semantic class: [triangles as (3,) vertex index arrays into the returned vertices]} of one geometry."""
    _cjio()
    from cjio.geom_help import triangulate_face_mapbox_earcut

    if g.get("type") == "GeometryInstance":
        g, vnp = _template(cm, g, vnp)
    depth = DEPTH.get(g.get("type"))
    if depth is None:
        return {}, vnp
    sem = g.get("semantics") or {}
    classes = [SURFACE_CLASS.get(s.get("type"), default_class) for s in sem.get("surfaces", [])]
    out: dict[str, list] = {}
    for rings, idx in _surfaces(g["boundaries"], sem.get("values"), depth):
        cls = classes[idx] if isinstance(idx, int) and idx < len(classes) else default_class
        if cls is None:                                   # closure surfaces are not real
            continue
        rings = [r for r in rings if len(r) >= 3]
        if not rings:
            continue
        tris, ok = triangulate_face_mapbox_earcut(rings, vnp)
        if ok and len(tris):
            out.setdefault(cls, []).append(np.asarray(tris, np.int64).reshape(-1, 3))
    return out, vnp


def _parts(cm, lod: str | None, box=None, obstacles: frozenset = frozenset()) -> list[Part]:
    """Every surface group of every object; with a box, ground-like ones clipped to it."""
    vnp = np.array(cm.j["vertices"], float).reshape(-1, 3)
    parts = []
    for oid, obj in cm.j["CityObjects"].items():
        default = OBJECT_CLASS.get(obj.get("type", ""), "wall")
        for g in _pick_geometry(obj, lod):
            by_class, verts = _triangles(cm, g, vnp, default)
            for cls, tris in by_class.items():
                f = np.concatenate(tris)
                used, inv = np.unique(f, return_inverse=True)
                part = Part(verts[used], inv.reshape(-1, 3), cls, _root(cm.j["CityObjects"], oid),
                            target=oid not in obstacles, kind=object_kind(obj.get("type", "")))
                if box is not None and default in CLIPPED:
                    part = _clip(part, box)
                if part is not None:
                    parts.append(part)
    return parts


def read_cityjson(path: Path, bbox=None, lod: str | None = None, reach: float = 0.0) -> Source:
    """A CityJSON file as a Source (source CRS, metres), optionally cut to `bbox` (XMIN, YMIN, XMAX, YMAX
    in the file's CRS; objects within `reach` of it kept as obstacles) and restricted to one LoD."""
    path = Path(path)
    cm, version = _load(path)
    obstacles: set[str] = set()
    if bbox is not None:
        cm, obstacles = _subset(cm, bbox, reach, path)
    cm.decompress()
    grown = None if bbox is None else grow(bbox, max(reach, CLIP_MARGIN_M))
    parts = _parts(cm, lod, grown, frozenset(obstacles))
    if not parts:
        what = f"at LoD {lod}" if lod is not None else "with surfaces"
        raise InputError(f"{path}: no city objects {what} (LoDs present: {sorted(_lods(cm)) or 'none'})")
    src = Source(path.stem.removesuffix(".city"), parts, _crs(cm), semantics=True)
    types = {}
    for obj in cm.j["CityObjects"].values():
        types[obj.get("type")] = types.get(obj.get("type"), 0) + 1
    src.notes.append(f"CityJSON {version}: " + ", ".join(f"{n} {t}" for t, n in sorted(types.items())))
    log.info("%s: %d surfaces groups from %d city objects", path, len(parts), len(cm.j["CityObjects"]))
    return src


def _lods(cm) -> set[str]:
    return {str(g.get("lod")) for o in cm.j["CityObjects"].values() for g in o.get("geometry", [])}


def is_cityjson(path: Path) -> bool:
    """A .json/.city.json file whose start says it is CityJSON."""
    path = Path(path)
    if path.suffix.lower() != ".json" or not path.is_file():
        return False
    with open(path, "rb") as f:
        head = f.read(4096)
    return b'"CityJSON"' in head or b"CityJSON" in io.BytesIO(head).read()
