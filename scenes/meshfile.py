"""A mesh file (OBJ + MTL + images, PLY, GLB/glTF, STL) as a `Source`: one part per geometry of the
file, in float64, with its own texture coordinates and image when it has them."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import trimesh

from scenes.source import Part, Source
from sgpg.errors import InputError
from sgpg.site.proxy import UNIT_SCALE, check_mesh_path

log = logging.getLogger(__name__)



def _float32_file(path: Path) -> bool:
    """The file stores coordinates as float32 (binary STL, glTF, PLY with `property float x`)."""
    suffix = path.suffix.lower()
    if suffix in (".glb", ".gltf"):
        return True
    with open(path, "rb") as f:
        head = f.read(4096)
    if suffix == ".stl":
        return not head.lstrip().lower().startswith(b"solid")
    if suffix == ".ply":
        text = head.split(b"end_header")[0].decode("latin-1")
        return any(line.split()[:3] == ["property", "float", "x"] or line.split()[:3] == ["property", "float32", "x"]
                   for line in text.splitlines())
    return False


def _texture(geom: trimesh.Trimesh):
    visual = geom.visual
    if getattr(visual, "kind", None) != "texture" or getattr(visual, "uv", None) is None:
        return None, None
    image = getattr(visual.material, "baseColorTexture", None) or getattr(visual.material, "image", None)
    if image is None or len(visual.uv) != len(geom.vertices):
        return None, None
    return np.asarray(visual.uv, float), np.asarray(image.convert("RGB"))


def _geometries(path: Path) -> list[trimesh.Trimesh]:
    try:
        loaded = trimesh.load(path, process=False)
    except Exception as exc:      # trimesh raises many types on corrupt files
        raise InputError(f"cannot read mesh {path}: {type(exc).__name__}: {exc}") from None
    if isinstance(loaded, trimesh.Scene):
        return [g for g in loaded.dump(concatenate=False) if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if isinstance(loaded, trimesh.Trimesh) and len(loaded.faces):
        return [loaded]
    raise InputError(f"mesh file {path} holds no triangle mesh")


def read_mesh_source(path: Path, units: str = "m", bbox=None, reach: float = 0.0) -> Source:
    """A mesh file as a Source (metres); with bbox, the faces over it as targets and those within `reach` of
    it (metres) as obstacles."""
    path = check_mesh_path(path)
    scale = UNIT_SCALE[units]
    parts, notes = [], []
    for k, g in enumerate(_geometries(path)):
        v = np.asarray(g.vertices, float) * scale
        if not np.isfinite(v).all():
            raise InputError(f"{path} has vertices with NaN or infinite coordinates")
        uv, image = _texture(g)
        parts.append(Part(v, np.asarray(g.faces, np.int64), "generic", f"geometry_{k:03d}", uv, image))
    if bbox is not None:
        parts = _crop(parts, [b * scale for b in bbox], reach, path)
    if _float32_file(path):
        big = max(float(np.abs(p.vertices).max()) for p in parts) / scale       # in the file's units
        step = 2.0 ** (np.floor(np.log2(max(big, 1e-30))) - 23) * scale           # float32 spacing there, metres
        if step > 0.001:
            notes.append(f"{path.name} stores float32 coordinates up to {big:,.0f}: they are quantised in steps of "
                         f"{1000 * step:.1f} mm")
            log.warning(notes[-1])
    return Source(path.stem, parts, notes=notes)


def _sub(p: Part, keep: np.ndarray, target: bool) -> Part:
    """The faces `keep` of a part, its vertices renumbered."""
    faces = p.faces[keep]
    used = np.unique(faces)
    remap = np.full(len(p.vertices), -1)
    remap[used] = np.arange(len(used))
    return Part(p.vertices[used], remap[faces], p.semantic, p.obj, None if p.uv is None else p.uv[used], p.image,
                target=target, kind=p.kind)


def _crop(parts: list[Part], bbox, reach: float, path: Path) -> list[Part]:
    """Faces whose centre lies over bbox (targets) or within reach of it (obstacles)."""
    x0, y0, x1, y1 = bbox
    out = []
    for p in parts:
        c = p.vertices[p.faces].mean(axis=1)
        inside = (c[:, 0] >= x0) & (c[:, 0] <= x1) & (c[:, 1] >= y0) & (c[:, 1] <= y1)
        near = ((c[:, 0] >= x0 - reach) & (c[:, 0] <= x1 + reach) & (c[:, 1] >= y0 - reach)
                & (c[:, 1] <= y1 + reach) & ~inside)
        out += [_sub(p, keep, target) for keep, target in ((inside, True), (near, False)) if keep.any()]
    if not any(p.target for p in out):
        v = np.concatenate([p.vertices for p in parts])
        raise InputError(f"{path}: nothing inside --bbox {','.join(f'{b:g}' for b in bbox)} (the mesh spans "
                         f"{v[:, 0].min():.0f},{v[:, 1].min():.0f},{v[:, 0].max():.0f},{v[:, 1].max():.0f})")
    return out
