"""Load and validate proxy meshes (OBJ/PLY/GLB/STL) for planning.

Cleaning: vertices merged, degenerate and duplicate faces dropped, normals oriented outward where the
mesh allows it (per watertight component). Refused with one clear error: unreadable files, empty
meshes, NaN/inf coordinates, and sizes that suggest millimetres or kilometres.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import trimesh

from sgpg.constants import MAX_SCENE_EXTENT_M, MIN_SCENE_EXTENT_M, TOL
from sgpg.errors import InputError

log = logging.getLogger(__name__)

SUPPORTED = (".obj", ".ply", ".glb", ".gltf", ".stl", ".off")
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "ft": 0.3048}


def read_mesh(path: Path) -> trimesh.Trimesh:
    """Read a mesh file as one triangle mesh (scene graphs are flattened), without cleaning it."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"mesh file {path} does not exist")
    if path.suffix.lower() not in SUPPORTED:
        raise InputError(f"mesh file {path} has an unsupported type {path.suffix!r}; use one of {', '.join(SUPPORTED)}")
    try:
        loaded = trimesh.load(path, force="mesh", process=False, skip_materials=True)
    except Exception as exc:  # trimesh raises many types on corrupt files
        raise InputError(f"cannot read mesh {path}: {exc}") from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise InputError(f"mesh file {path} holds no triangle mesh")
    return loaded


def clean_mesh(mesh: trimesh.Trimesh, name: str = "mesh") -> trimesh.Trimesh:
    """Validate and clean a mesh in place-safe fashion; returns a new mesh."""
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise InputError(f"{name} is empty (no faces)")
    verts = np.asarray(mesh.vertices, dtype=float)
    if not np.isfinite(verts).all():
        bad = int((~np.isfinite(verts)).any(axis=1).sum())
        raise InputError(f"{name} has {bad} vertices with NaN or infinite coordinates")
    m = trimesh.Trimesh(verts, np.asarray(mesh.faces), process=False)
    m.merge_vertices(digits_vertex=int(-np.log10(TOL.merge_m)))
    n0 = len(m.faces)
    m.update_faces(m.nondegenerate_faces(height=1e-9))
    m.update_faces(m.area_faces > TOL.area_m2)
    m.update_faces(m.unique_faces())
    m.remove_unreferenced_vertices()
    if len(m.faces) == 0:
        raise InputError(f"{name} has only degenerate faces")
    if len(m.faces) < n0:
        log.info("%s: dropped %d degenerate or duplicate faces", name, n0 - len(m.faces))
    _orient_outward(m)
    return m


def _orient_outward(mesh: trimesh.Trimesh) -> None:
    """Make winding consistent and flip closed components whose volume is negative (inside out)."""
    trimesh.repair.fix_winding(mesh)
    comps = trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(len(mesh.faces)))
    faces = mesh.faces.copy()
    flipped = 0
    for comp in comps:
        sub = mesh.submesh([comp], append=True, repair=False)
        if sub.is_watertight and sub.volume < 0:
            faces[comp] = faces[comp][:, ::-1]
            flipped += 1
    if flipped:
        mesh.faces = faces
        log.info("flipped %d inside-out closed components", flipped)


def check_units(mesh: trimesh.Trimesh, name: str = "mesh") -> None:
    """Refuse a mesh whose size suggests it is not in metres."""
    extent = float(np.ptp(mesh.vertices, axis=0).max())
    if extent > MAX_SCENE_EXTENT_M:
        raise InputError(f"{name} spans {extent:,.0f} units; that looks like millimetres or centimetres, not metres "
                         f"(pass --units mm|cm to convert, or --no-size-check to use it as it is)")
    if extent < MIN_SCENE_EXTENT_M:
        raise InputError(f"{name} spans only {extent:.4g} units; that looks like kilometres, not metres "
                         f"(pass --units km to convert, or --no-size-check to use it as it is)")


def load_proxy(path: Path, units: str = "m", size_check: bool = True) -> trimesh.Trimesh:
    """Read, convert to metres, validate and clean a proxy or GT mesh file."""
    if units not in UNIT_SCALE:
        raise InputError(f"unknown units {units!r}; choose one of {', '.join(UNIT_SCALE)}")
    mesh = read_mesh(path)
    mesh = clean_mesh(mesh, name=str(path))
    if UNIT_SCALE[units] != 1.0:
        mesh.apply_scale(UNIT_SCALE[units])
    if size_check:
        check_units(mesh, name=str(path))
    log.info("loaded %s: %d vertices, %d faces", path, len(mesh.vertices), len(mesh.faces))
    return mesh
