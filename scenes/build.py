"""Write a scene folder (the `RUN/scene/` contract): textured GT, three proxies, scene.json."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import trimesh

from scenes.atlas import write_textured
from scenes.model import SceneSpec, ground_pieces
from scenes.proxies import PROXY_KINDS, build_proxies
from scenes.surfaces import get_profile, sun_at
from scenes.texture import MATERIALS, Material
from sgpg.contract.files import atomic_dir
from sgpg.contract.paths import SceneFiles
from sgpg.contract.records import SCENE_FORMAT, SceneRecord
from sgpg.errors import InputError

log = logging.getLogger(__name__)



@dataclass(frozen=True)
class SceneResult:
    path: Path
    n_gt_faces: int
    proxy_faces: dict
    texture_px: list
    seconds: dict
    deficits: dict = field(default_factory=dict)


def _material(name: str, scale: float) -> Material | None:
    """The procedural material of a name; None for "own" (a mesh that keeps its texture)."""
    if name == "own":
        return None
    m = MATERIALS[name]
    return m if scale == 1.0 else replace(m, texel_m=m.texel_m * scale)


BUILT_IN_KINDS = {"building": "building", "tree": "vegetation", "bridge": "bridge"}   # SceneObject.kind -> Part.kind


def gt_meshes(spec: SceneSpec) -> list[tuple[trimesh.Trimesh, Material]]:
    """Every GT mesh of the scene (objects and ground) with its material."""
    meshes = [(m, _material(mat, spec.texture_scale)) for o in spec.objects for m, mat in o.parts]
    for o in spec.objects:                      # an imported site's parts carry their own kinds
        for m, _ in o.parts:
            m.metadata.setdefault("kind", BUILT_IN_KINDS.get(o.kind, "other"))
    ground = ground_pieces(spec)
    for m, _ in ground:
        m.metadata["kind"] = "ground"
    return meshes + [(m, _material(mat, spec.texture_scale)) for m, mat in ground]


def _surfaces(spec: SceneSpec, meshes, surfaces: str, sun_time: str, paint_contrast: float | None = None):
    """(profile or None when clean, Sunlight or None, scene.json's "surfaces") of a scene; `paint_contrast`
    replaces the profile's."""
    profile = get_profile(surfaces)
    if profile.clean:
        if paint_contrast is not None:
            raise InputError("--paint-contrast changes a surface profile; clean has none (give --surfaces default)")
        return None, None, {"profile": "clean"}
    if paint_contrast is not None:
        profile = replace(profile, paint_contrast=float(paint_contrast))
    sunlight = None
    doc = {"profile": profile.name, "paint_contrast": profile.paint_contrast}
    if profile.sunlit:
        from scenes.shadows import Sunlight

        sun = sun_at(spec.origin, sun_time)
        sunlight = Sunlight([m for m, _ in meshes], sun, profile)
        doc["sun"] = sun.describe() | {"asked": sun_time}
    return profile, sunlight, doc


def write_scene(spec: SceneSpec, out: Path, overwrite: bool = False, progress=None,
                atlas_px: int = 2048, surfaces: str = "clean", sun_time: str = "2023-05-15T10:30",
                paint_contrast: float | None = None) -> SceneResult:
    """Generate `spec` into folder `out` atomically (nothing is left behind on failure)."""
    out = Path(out)
    times = {}
    with atomic_dir(out, overwrite) as tmp:
        t0 = time.perf_counter()
        meshes = gt_meshes(spec)
        profile, sunlight, surface_doc = _surfaces(spec, meshes, surfaces, sun_time, paint_contrast)
        textured = write_textured(meshes, tmp, spec.seed, atlas_px, progress, profile, sunlight)
        if sunlight is not None:
            dark, texels = sunlight.shadowed_share
            surface_doc["unlit_texels"] = round(dark / max(texels, 1), 4)     # in shadow or turned away
        times["gt_textured_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        meshes = gt_meshes(spec)
        proxies, deficits = build_proxies(spec, [m for m, _ in meshes])
        for kind in PROXY_KINDS:
            proxies[kind].export(tmp / f"proxy_{kind}.obj", include_normals=False)
        times["proxies_s"] = time.perf_counter() - t0
        zs = np.concatenate([np.asarray(m.vertices)[:, 2] for m, _ in meshes]) if meshes else np.zeros(1)
        doc = scene_json(spec, textured, proxies, deficits, (float(zs.min()), float(zs.max()))) | {"surfaces": surface_doc}
        SceneRecord.from_dict(doc, str(SceneFiles(out).scene_json), tmp).write(SceneFiles(tmp).scene_json)   # as it will be read
    log.info("scene %s written to %s (%d GT faces)", spec.name, out, textured.n_faces)
    return SceneResult(out, textured.n_faces, {k: len(m.faces) for k, m in proxies.items()},
                       textured.texture_px, times, deficits)


def origin_entry(lat: float, lon: float, h: float, import_info: dict) -> dict:
    """scene.json's origin: position and what its height is measured from (ellipsoidal | amsl |
    unknown, then the datum in words)."""
    datum = import_info.get("height_reference", "ellipsoidal: the built-in scene's WGS84 origin")
    return {"lat_deg": lat, "lon_deg": lon, "h_m": h, "height_reference": datum.split(":")[0], "height_datum": datum}


def scene_json(spec: SceneSpec, textured, proxies: dict, deficits: dict | None = None,
               gt_z: tuple[float, float] | None = None) -> dict:
    """scene.json; its bounds are the site's area (a cut site's targets) and the GT's true heights (gt_z: lowest and highest GT
    vertex, so that ground below z = 0, as in a city model whose feet stand lower than its median ground,
    is within them)."""
    lat, lon, h = spec.origin if spec.origin is not None else (None, None, None)
    zmax = max([o.z_max for o in spec.objects] + [0.0])
    zmin = 0.0
    if gt_z is not None:
        zmin, zmax = min(zmin, gt_z[0]), max(zmax, gt_z[1])
    xmin, ymin, xmax, ymax = spec.bounds
    if spec.area:                          # a cut site: the site is its targets, the obstacles around it are not
        (xmin, ymin), (xmax, ymax) = spec.area["targets"]["min"], spec.area["targets"]["max"]
    return {
        "format": SCENE_FORMAT,
        "name": spec.name,
        "seed": spec.seed,
        "units": "m",
        "frame": "local ENU (x east, y north, z up); origin at the geodetic point below",
        "origin": None if spec.origin is None else origin_entry(lat, lon, h, spec.import_info),
        "bounds": {"min": [xmin, ymin, zmin], "max": [xmax, ymax, zmax]},
        "ground_z": 0.0,
        "import_offset_m": list(spec.offset),
        "gt": {"mesh": "gt_mesh.obj", "parts": textured.parts, "textures": textured.textures,
               "texture_px": textured.texture_px, "n_faces": textured.n_faces, "n_charts": textured.n_charts},
        "proxies": {k: {"mesh": f"proxy_{k}.obj", "n_faces": int(len(m.faces))}
                    | ({"deficit": deficits[k]} if deficits and k in deficits else {}) for k, m in proxies.items()},
        "objects": [o.describe() for o in spec.objects],
        **({"import": spec.import_info} if spec.import_info else {}),
        **({"area": spec.area} if spec.area else {}),
    }
