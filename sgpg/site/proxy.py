"""Load and validate proxy meshes (OBJ/PLY/GLB/STL) for planning.

Cleaning: vertices merged, degenerate and duplicate faces dropped, normals oriented outward: closed
components by the sign of their volume, open ones (a ground sheet with roofless or bottomless
buildings, as city models come) by looking from outside: rays cast down from above the mesh and in
from its four sides must meet the front of the faces they hit first; a component that shows mostly
its back to them has inward normals and is flipped, with a warning (a flat sheet, which has no
inside, is left as given, but for the ground sheet under the other parts, which faces up). Refused with one clear error:
unreadable files, empty meshes, NaN/inf coordinates, and sizes that suggest millimetres or kilometres.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import trimesh

from sgpg.constants import MAX_SCENE_EXTENT_M, MIN_SCENE_EXTENT_M, TOL
from sgpg.errors import InputError
from sgpg.site.sniff import sniff

log = logging.getLogger(__name__)

SUPPORTED = (".obj", ".ply", ".glb", ".gltf", ".stl", ".off")
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "ft": 0.3048}


def check_mesh_path(path: Path) -> Path:
    """The path of a readable mesh file of a supported type; InputError (one line) otherwise."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path} is a directory, not a mesh file")
    if not path.is_file():
        raise InputError(f"mesh file {path} does not exist")
    if path.suffix.lower() not in SUPPORTED:
        raise InputError(f"mesh file {path} has an unsupported type {path.suffix!r}; use one of {', '.join(SUPPORTED)}")
    sniff(path)
    return path


def read_mesh(path: Path) -> trimesh.Trimesh:
    """Read a mesh file as one triangle mesh (scene graphs are flattened), without cleaning it."""
    path = check_mesh_path(path)
    try:
        try:
            loaded = trimesh.load(path, force="mesh", process=False, skip_materials=True)
        except KeyError:       # OBJ object names in braces ({GUID}, as CityJSON exporters write them) need materials
            loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on corrupt files
        raise InputError(f"cannot read mesh {path}: {type(exc).__name__}: {exc}") from None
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
    _orient_open_components(mesh, comps)


def outside_views(mesh: trimesh.Trimesh, n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Faces first hit by rays from outside (down from above on an n x n grid, and in from the four
    sides), and whether each hit face's normal points back at the ray (its front seen)."""
    from sgpg.geometry.raycast import Raycaster

    lo, hi = mesh.bounds
    pad = 1.0 + 0.01 * float(np.ptp(mesh.vertices, axis=0).max())
    u = (np.arange(n) + 0.5) / n
    origins, dirs = [], []
    gx, gy = np.meshgrid(lo[0] + u * (hi[0] - lo[0]), lo[1] + u * (hi[1] - lo[1]))
    origins.append(np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, hi[2] + pad)])
    dirs.append(np.tile([0.0, 0.0, -1.0], (gx.size, 1)))
    gz = lo[2] + u * (hi[2] - lo[2])
    for axis, side, d in ((0, lo[0] - pad, 1.0), (0, hi[0] + pad, -1.0), (1, lo[1] - pad, 1.0), (1, hi[1] + pad, -1.0)):
        other = 1 - axis
        ga, gb = np.meshgrid(lo[other] + u * (hi[other] - lo[other]), gz)
        o = np.zeros((ga.size, 3))
        o[:, axis], o[:, other], o[:, 2] = side, ga.ravel(), gb.ravel()
        v = np.zeros(3)
        v[axis] = d
        origins.append(o), dirs.append(np.tile(v, (ga.size, 1)))
    o, d = np.concatenate(origins), np.concatenate(dirs)
    rc = Raycaster(mesh)
    _, face = rc.cast(o, d)
    hit = face >= 0
    front = np.einsum("ij,ij->i", rc.face_normals[face[hit]], d[hit]) < 0
    return face[hit], front


def _orient_open_components(mesh: trimesh.Trimesh, comps) -> None:
    faces, front = outside_views(mesh)
    if len(faces) == 0:
        return
    comp_of = np.empty(len(mesh.faces), np.int64)
    for k, comp in enumerate(comps):
        comp_of[comp] = k
    hits = np.bincount(comp_of[faces], minlength=len(comps))
    backs = np.bincount(comp_of[faces], weights=~front, minlength=len(comps))
    # a flat sheet has no inside: which way it should face cannot be told from outside, so it is left as
    # given, except the ground sheet under other parts, which faces up
    n, zmin = mesh.face_normals, float(mesh.bounds[0, 2])
    sheet = np.array([np.abs(n[c] @ n[c[0]]).min() > 0.9998 for c in comps])
    ground = np.array([s and len(comps) > 1 and abs(n[c[0], 2]) > 0.9998
                       and np.ptp(mesh.triangles[c][:, :, 2]) < 1e-6 and mesh.triangles[c][:, :, 2].min() - zmin < 1e-6
                       for s, c in zip(sheet, comps)])
    flip = np.flatnonzero((hits >= 3) & (backs > 0.5 * hits) & (~sheet | ground))
    if len(flip) == 0:
        return
    new = mesh.faces.copy()
    for k in flip:
        new[comps[k]] = new[comps[k]][:, ::-1]
    mesh.faces = new
    share = backs[flip].sum() / max(hits.sum(), 1)
    log.warning("the proxy's normals pointed inward in %d of %d parts (%.0f%% of what is seen from outside): "
                "flipped to face outward", len(flip), len(comps), 100 * share)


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


def deficit_cause(d: dict) -> str:
    """' (its vegetation 15.78 m, building 0.20 m)': what a proxy's recorded deficit (scene.json) is made of."""
    kinds = sorted(((k, v.get("max_m", 0.0)) for k, v in (d.get("by_kind") or {}).items()), key=lambda kv: -kv[1])
    shown = [f"{k} {m:.2f} m" for k, m in kinds if m > 0.005]
    return f" (its {', '.join(shown)})" if shown else ""
