"""Plane segmentation of a proxy by region growing over face adjacency (section 3.1.3).

Before growing, hidden faces are removed: faces at ground level that face down (a building's
bottom) and faces enclosed in a closed solid (e.g. ground running under a box). Seeds are taken in
order of decreasing face area (deterministic). A face joins a region when its normal is within
`angle_deg` of the region's normal and its centroid within `distance_m` of the region's plane; the
region's plane is refit (area-weighted) as it grows. Regions smaller than `min_region_m2` are then
merged into the adjacent region with the most similar normal if that is within `merge_angle_deg`;
what remains small is left for point primitives. Every kept face ends in exactly one region.

Defaults were tuned on the built-in scenes: 10 deg / 0.15 m keeps each wall, roof slope and ground
tile whole on all three proxies, and splits icosphere tree blobs (neighbour normals ~20 deg apart)
into small regions, which become point primitives.
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass

import numpy as np
import scipy.sparse
import trimesh

from sgpg.errors import InputError
from sgpg.options import opt

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SegmentConfig:
    angle_deg: float = opt(10.0, "region growing: largest normal angle to the region's plane, deg")
    distance_m: float = opt(0.15, "region growing: largest distance to the region's plane, m")
    min_region_m2: float = opt(0.5, "fragments below this area are merged into a similar neighbour, m^2")
    merge_angle_deg: float = opt(20.0, "largest normal angle for merging a fragment into a neighbour, deg")
    ground_tol_m: float = opt(0.2, "faces facing down this close to the ground are hidden, m")
    drop_hidden: bool = opt(True, "drop hidden faces (facing the ground, or enclosed in solids)")


@dataclass(frozen=True)
class Segmentation:
    mesh: trimesh.Trimesh               # the visible proxy faces (hidden ones removed), merged vertices
    labels: np.ndarray                  # (n_faces,) int region per face, 0..n_regions-1
    normals: np.ndarray                 # (n_regions, 3) float, unit, area-weighted region normal
    centroids: np.ndarray               # (n_regions, 3) float, area-weighted centroid
    areas: np.ndarray                   # (n_regions,) float m^2
    n_hidden: int                       # faces removed as hidden
    ground_z: float

    @property
    def n_regions(self) -> int:
        return len(self.areas)


def visible_faces(mesh: trimesh.Trimesh, ground_z: float, tol: float) -> np.ndarray:
    """(n,) bool mask of faces that some camera could see."""
    from sgpg.geometry.raycast import Raycaster

    n = mesh.face_normals
    c = mesh.triangles_center
    bottom = (n[:, 2] < -0.9) & (c[:, 2] < ground_z + tol)
    # enclosed: the centroid and the three corners (pulled 10% towards the centroid) are all inside a
    # solid; a face only partly covered (a roof under a rooftop tank) stays, and the sampling drops
    # the samples that fall in the covered part (sgpg.primitives.sampling.drop_hidden)
    tri = mesh.vertices[mesh.faces]
    probes = np.concatenate([c[:, None, :], 0.9 * tri + 0.1 * c[:, None, :]], axis=1)     # (n, 4, 3)
    dirs = np.repeat(n[:, None, :], 4, axis=1)
    inside = Raycaster(mesh).inside_solid((probes + dirs * 1e-3).reshape(-1, 3), dirs.reshape(-1, 3))
    enclosed = inside.reshape(-1, 4).all(axis=1)
    return ~(bottom | enclosed)


def visible_mesh(mesh: trimesh.Trimesh, ground_z: float, config: SegmentConfig = SegmentConfig()) -> trimesh.Trimesh:
    """A copy of the mesh (vertices merged) without the faces no camera could see (when drop_hidden)."""
    m = mesh.copy()
    m.merge_vertices()
    if config.drop_hidden:
        m.update_faces(visible_faces(m, float(ground_z), config.ground_tol_m))
        m.remove_unreferenced_vertices()
    return m


def _adjacency_csr(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    adj = mesh.face_adjacency
    n = len(mesh.faces)
    rows = np.concatenate([adj[:, 0], adj[:, 1]])
    cols = np.concatenate([adj[:, 1], adj[:, 0]])
    g = scipy.sparse.csr_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(n, n))
    g.sort_indices()
    return g.indptr, g.indices


def _grow(normals, centres, areas, indptr, indices, cos_t, dist_t) -> np.ndarray:
    """Region growing; returns (n,) labels. Pure-Python BFS over precomputed CSR neighbours."""
    n = len(areas)
    labels = np.full(n, -1, np.int64)
    order = np.lexsort((np.arange(n), -areas))
    nl, cl, al = normals.tolist(), centres.tolist(), areas.tolist()
    ip, ix = indptr.tolist(), indices.tolist()
    region = 0
    for seed in order.tolist():
        if labels[seed] >= 0:
            continue
        labels[seed] = region
        sn = list(nl[seed])
        # running area-weighted sums for the plane: sum(a*n), sum(a*c), sum(a)
        wn = [sn[0] * al[seed], sn[1] * al[seed], sn[2] * al[seed]]
        wc = [cl[seed][0] * al[seed], cl[seed][1] * al[seed], cl[seed][2] * al[seed]]
        wa = al[seed]
        pn, pc = sn, list(cl[seed])
        queue = deque([seed])
        added = 0
        while queue:
            f = queue.popleft()
            for k in range(ip[f], ip[f + 1]):
                g = ix[k]
                if labels[g] >= 0:
                    continue
                gn = nl[g]
                if gn[0] * pn[0] + gn[1] * pn[1] + gn[2] * pn[2] < cos_t:
                    continue
                gc = cl[g]
                if abs((gc[0] - pc[0]) * pn[0] + (gc[1] - pc[1]) * pn[1] + (gc[2] - pc[2]) * pn[2]) > dist_t:
                    continue
                labels[g] = region
                queue.append(g)
                a = al[g]
                wn[0] += gn[0] * a; wn[1] += gn[1] * a; wn[2] += gn[2] * a  # noqa: E702
                wc[0] += gc[0] * a; wc[1] += gc[1] * a; wc[2] += gc[2] * a  # noqa: E702
                wa += a
                added += 1
                if added % 16 == 0:          # refit the plane now and then (cheap, keeps it stable)
                    norm = (wn[0] ** 2 + wn[1] ** 2 + wn[2] ** 2) ** 0.5 or 1.0
                    pn = [wn[0] / norm, wn[1] / norm, wn[2] / norm]
                    pc = [wc[0] / wa, wc[1] / wa, wc[2] / wa]
        region += 1
    return labels


def _region_stats(labels, normals, centres, areas, k):
    a = np.bincount(labels, weights=areas, minlength=k)
    wn = np.stack([np.bincount(labels, weights=normals[:, i] * areas, minlength=k) for i in range(3)], axis=1)
    wc = np.stack([np.bincount(labels, weights=centres[:, i] * areas, minlength=k) for i in range(3)], axis=1)
    rn = wn / np.maximum(np.linalg.norm(wn, axis=1, keepdims=True), 1e-12)
    return rn, wc / np.maximum(a, 1e-12)[:, None], a


def _merge_small(labels, mesh, normals, centres, areas, cfg: SegmentConfig) -> np.ndarray:
    """Merge regions below min_region_m2 into their most similar adjacent region (one pass, smallest first)."""
    k = labels.max() + 1
    rn, _, ra = _region_stats(labels, normals, centres, areas, k)
    adj = mesh.face_adjacency
    la, lb = labels[adj[:, 0]], labels[adj[:, 1]]
    cross = la != lb
    pairs = np.unique(np.sort(np.c_[la[cross], lb[cross]], axis=1), axis=0)
    cos_m = np.cos(np.radians(cfg.merge_angle_deg))
    parent = np.arange(k)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    neighbours: dict[int, list[int]] = {}
    for a, b in pairs.tolist():
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    for r in np.argsort(ra, kind="stable").tolist():
        if ra[r] >= cfg.min_region_m2:
            break
        best, best_cos = -1, cos_m
        for nb in neighbours.get(r, []):
            c = float(rn[r] @ rn[find(nb)])
            if c > best_cos and find(nb) != find(r):
                best, best_cos = find(nb), c
        if best >= 0:
            parent[find(r)] = best
    roots = np.array([find(i) for i in range(k)])
    _, new = np.unique(roots, return_inverse=True)
    return new[labels]


def segment(mesh: trimesh.Trimesh, config: SegmentConfig = SegmentConfig(), ground_z: float | None = None) -> Segmentation:
    """Segment a proxy mesh (world ENU metres) into planar regions."""
    if len(mesh.faces) == 0:
        raise InputError("the proxy has no faces to segment")
    gz = float(mesh.bounds[0, 2]) if ground_z is None else float(ground_z)
    m = visible_mesh(mesh, gz, config)
    n_hidden = len(mesh.faces) - len(m.faces)
    if len(m.faces) == 0:
        raise InputError("the proxy has no visible faces (all are hidden under or inside solids)")
    normals = np.asarray(m.face_normals)
    centres = np.asarray(m.triangles_center)
    areas = np.asarray(m.area_faces)
    indptr, indices = _adjacency_csr(m)
    labels = _grow(normals, centres, areas, indptr, indices, np.cos(np.radians(config.angle_deg)), config.distance_m)
    labels = _merge_small(labels, m, normals, centres, areas, config)
    rn, rc, ra = _region_stats(labels, normals, centres, areas, labels.max() + 1)
    log.info("segmented %d faces into %d regions (%d hidden faces dropped)", len(m.faces), len(ra), n_hidden)
    return Segmentation(m, labels, rn, rc, ra, n_hidden, gz)
