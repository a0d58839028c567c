"""Mesh builders for procedural scenes: prisms, pitched roofs, trees, domes, tanks.

Pure functions returning `trimesh.Trimesh` in world ENU metres with outward-facing normals. Hidden
faces (a building's bottom on the ground) are left out of ground-truth parts; `closed=True` keeps
them for proxies, which other tools may want watertight.
"""

from __future__ import annotations

import numpy as np
import shapely
import trimesh
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient


def triangulate(polygon: Polygon) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate a polygon (holes kept) in its XY plane.

    Returns (n, 2) float vertices and (m, 3) int faces wound counter-clockwise (normal +z).
    Uses shapely's constrained Delaunay triangulation so that no extra triangulation engine is needed.
    """
    tris = shapely.constrained_delaunay_triangles(polygon)
    coords = np.array([np.asarray(t.exterior.coords)[:3] for t in tris.geoms], dtype=float)
    if len(coords) == 0:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)
    verts, inverse = np.unique(coords.reshape(-1, 2).round(9), axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3)
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    faces[cross < 0] = faces[cross < 0][:, [0, 2, 1]]
    return verts, faces[np.abs(cross) > 1e-12]


def _rings(polygon) -> list[np.ndarray]:
    """Every ring of a Polygon or MultiPolygon, exteriors CCW and holes CW."""
    rings = []
    for part in getattr(polygon, "geoms", [polygon]):
        part = orient(part, 1.0)
        rings += [np.asarray(part.exterior.coords)[:-1]] + [np.asarray(r.coords)[:-1] for r in part.interiors]
    return rings


def walls(polygon: Polygon, z0: float, z1: float) -> trimesh.Trimesh:
    """Vertical walls along every ring of `polygon` from z0 to z1, normals pointing out of the solid."""
    verts, faces = [], []
    for ring in _rings(polygon):
        a = ring
        b = np.roll(ring, -1, axis=0)
        n = len(ring)
        base = sum(len(v) for v in verts)
        quad = np.concatenate([np.c_[a, np.full(n, z0)], np.c_[b, np.full(n, z0)],
                               np.c_[b, np.full(n, z1)], np.c_[a, np.full(n, z1)]])
        verts.append(quad)
        i = np.arange(n) + base
        faces.append(np.c_[i, i + n, i + 2 * n])
        faces.append(np.c_[i, i + 2 * n, i + 3 * n])
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)


def cap(polygon: Polygon, z: float, up: bool = True) -> trimesh.Trimesh:
    """A flat horizontal face covering `polygon` at height z, facing up (or down)."""
    v2, f = triangulate(polygon)
    faces = f if up else f[:, ::-1]
    return trimesh.Trimesh(np.c_[v2, np.full(len(v2), z)], faces, process=False)


def prism(polygon: Polygon, z0: float, z1: float, bottom: bool = False, top: bool = True) -> trimesh.Trimesh:
    """A vertical extrusion of `polygon` between z0 and z1. The bottom face is only added on request."""
    parts = [walls(polygon, z0, z1)]
    if top:
        parts.append(cap(polygon, z1, up=True))
    if bottom:
        parts.append(cap(polygon, z0, up=False))
    return trimesh.util.concatenate(parts)


def oriented_rect(cx: float, cy: float, length: float, width: float, angle_rad: float) -> Polygon:
    """A rectangle centred at (cx, cy) with its length along direction `angle_rad` from +x."""
    u = np.array([np.cos(angle_rad), np.sin(angle_rad)])
    v = np.array([-u[1], u[0]])
    c = np.array([cx, cy])
    pts = [c + sx * length / 2 * u + sy * width / 2 * v for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return Polygon(pts)


def _faces_outward(verts: np.ndarray, faces: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Flip faces of a star-shaped solid so that their normals point away from `centre`."""
    tri = verts[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    inward = np.einsum("ij,ij->i", normal, tri.mean(axis=1) - centre) < 0
    faces = faces.copy()
    faces[inward] = faces[inward][:, ::-1]
    return faces


def pitched_roof(cx: float, cy: float, length: float, width: float, angle_rad: float,
                 eave_z: float, ridge_z: float, hip: float = 0.0) -> trimesh.Trimesh:
    """A gabled (hip=0) or hipped (0<hip<length/2) roof over an oriented rectangle.

    The ridge runs along the length at `ridge_z`; `hip` is how far the ridge ends are set back from
    the gable walls. Gable ends are closed with vertical triangles.
    """
    u = np.array([np.cos(angle_rad), np.sin(angle_rad), 0.0])
    v = np.array([-u[1], u[0], 0.0])
    c = np.array([cx, cy, eave_z])
    L, W = length / 2, width / 2
    e = [c - L * u - W * v, c + L * u - W * v, c + L * u + W * v, c - L * u + W * v]
    h = min(max(hip, 0.0), L - 1e-3)
    r0 = c - (L - h) * u + np.array([0, 0, ridge_z - eave_z])
    r1 = c + (L - h) * u + np.array([0, 0, ridge_z - eave_z])
    verts = np.array(e + [r0, r1])
    faces = np.array([[0, 1, 5], [0, 5, 4],     # slope on the -v side
                      [2, 3, 4], [2, 4, 5],     # slope on the +v side
                      [3, 0, 4], [1, 2, 5]])    # hips, or vertical gable triangles when hip == 0
    centre = np.array([cx, cy, eave_z + 1e-3])
    return trimesh.Trimesh(verts, _faces_outward(verts, faces, centre), process=False)


def blob(centre: np.ndarray, radii: np.ndarray, rng: np.random.Generator, subdivisions: int = 3,
         roughness: float = 0.12) -> trimesh.Trimesh:
    """An irregular closed ellipsoid (tree crown, bush): an icosphere with seeded radial noise."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    dirs = sphere.vertices
    # Smooth radial noise: a few random spherical bumps, so the surface stays star-shaped.
    bumps = rng.normal(size=(8, 3))
    bumps /= np.linalg.norm(bumps, axis=1, keepdims=True)
    weights = rng.uniform(-1, 1, size=8)
    field = (weights[None, :] * np.exp(4.0 * (dirs @ bumps.T - 1.0))).sum(axis=1)
    field += 0.3 * rng.uniform(-1, 1, size=len(dirs))
    scale = 1.0 + roughness * field / max(np.abs(field).max(), 1e-9)
    verts = np.asarray(centre) + dirs * scale[:, None] * np.asarray(radii)
    return trimesh.Trimesh(verts, sphere.faces.copy(), process=False)


def cylinder(centre_xy: tuple[float, float], radius: float, z0: float, z1: float, sections: int = 16,
             top: bool = True) -> trimesh.Trimesh:
    """A vertical cylinder (tank, trunk, column) with its top cap and no bottom."""
    t = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    ring = Polygon(np.c_[centre_xy[0] + radius * np.cos(t), centre_xy[1] + radius * np.sin(t)])
    return prism(ring, z0, z1, bottom=False, top=top)


def dome(centre: np.ndarray, radius: float, subdivisions: int = 3) -> trimesh.Trimesh:
    """The upper half of a sphere standing on the plane z = centre[2]."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    keep = sphere.vertices[sphere.faces][:, :, 2].min(axis=1) >= -1e-9
    half = trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)
    half.remove_unreferenced_vertices()
    half.apply_translation(centre)
    return half


def box(cx: float, cy: float, sx: float, sy: float, z0: float, z1: float, angle_rad: float = 0.0,
        bottom: bool = False) -> trimesh.Trimesh:
    """An oriented box as a prism (bottom face only on request)."""
    return prism(oriented_rect(cx, cy, sx, sy, angle_rad), z0, z1, bottom=bottom)
