"""A site's source model in the frame of a scene imported from it, for judging a plan against everything the
file holds rather than against the cut that was imported (`sgpg check --against FILE`).

The scene's own record says how it was imported (scene.json "import": the CRS, or the offset of a local
frame, and the units); the file is read whole (every object at its highest LoD), put in the scene frame the
same way, and only the surfaces whose extent comes within `pad` of the flight are kept, so that a city-wide
file costs the memory of the part the flight can reach.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import trimesh

from scenes.georef import Georef, check_crs, vertical_datum
from sgpg.contract.records import SceneRecord
from sgpg.errors import InputError

log = logging.getLogger(__name__)


def scene_georef(scene: SceneRecord) -> Georef:
    """The transform the scene was imported with."""
    imp = scene.raw.get("import")
    if not imp:
        raise InputError(f"scene {scene.name} was not imported from a file (a built-in scene): nothing to check it "
                         f"against but its proxy or its GT")
    crs = imp.get("source_crs")
    if crs:
        text, name = check_crs(crs)
        if scene.origin is None:
            raise InputError(f"scene {scene.name} has a CRS but no origin in scene.json")
        return Georef(text, name, scene.origin, vertical_datum(text), np.zeros(3))
    return Georef(None, None, scene.origin, "", np.asarray(scene.raw.get("import_offset_m", [0, 0, 0]), float))


def source_near(path: Path, scene: SceneRecord, extent: np.ndarray, pad: float) -> trimesh.Trimesh:
    """The surfaces of the source file `path` (scene frame) whose xy extent comes within pad of extent (2, 2)."""
    from scenes.importer import read_source

    path = Path(path)
    if not path.is_file():
        raise InputError(f"--against {path}: no such file")
    imp = scene.raw.get("import") or {}
    geo = scene_georef(scene)
    if imp.get("source") and imp["source"] != path.name:
        log.warning("the scene was imported from %s; checking against %s in the same frame", imp["source"], path.name)
    src = read_source(path, imp.get("units", "m"), None, None)
    sizes = np.cumsum([0] + [len(p.vertices) for p in src.parts])
    enu = geo.to_enu(src.vertices())
    lo, hi = np.asarray(extent, float)[0] - pad, np.asarray(extent, float)[1] + pad
    meshes = []
    for k, p in enumerate(src.parts):
        v = enu[sizes[k]:sizes[k + 1]]
        if (v[:, :2].max(axis=0) >= lo).all() and (v[:, :2].min(axis=0) <= hi).all():
            meshes.append(trimesh.Trimesh(v, p.faces, process=False))
    if not meshes:
        raise InputError(f"--against {path}: nothing of it lies within {pad:g} m of the flight (another site, or "
                         f"another frame?)")
    log.info("%s: %d of %d surface groups within %.0f m of the flight", path, len(meshes), len(src.parts), pad)
    return trimesh.util.concatenate(meshes)
