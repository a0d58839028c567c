"""Geometric primitives from a segmentation (section 3.1.3): polygons, lines and points.

- Polygon: each planar region of at least `point_max_m2` traced into shapely polygons (holes kept) in
  the region's plane frame (u horizontal along the plane, v = n x u; for horizontal planes u = east).
- Line: the shared boundary of two adjacent polygon regions, cut into straight runs along the
  planes' intersection, with the average of the two normals and the dihedral angle theta.
- Point: each region below `point_max_m2` (curved or fragmented detail such as trees), at its
  area-weighted centroid with its normal and the area it represents.

The dihedral angle theta is measured through free space (the side the normals point to): 180 deg
for a flat continuation, 270 deg for a convex right-angle edge (a box's roof edge), 90 deg for a
concave right-angle corner (a wall standing on the ground). This is our reading of the paper's
theta; the overlap model (sgpg.reconstructability.overlap) computes for which theta a line is reconstructable.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from sgpg.options import opt
from sgpg.primitives.segment import Segmentation

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PrimitiveConfig:
    point_max_m2: float = opt(4.0, "regions smaller than this are point primitives, m^2")
    min_polygon_m2: float = opt(0.05, "polygon pieces smaller than this are dropped (slivers), m^2")
    min_line_m: float = opt(0.3, "shorter shared boundaries are not line primitives, m")
    line_gap_m: float = opt(0.05, "collinear pieces closer than this join into one line, m")


@dataclass(frozen=True)
class PolygonPrimitive:
    id: int
    region: int
    polygon: Polygon                # in plane coordinates (u, v), metres
    origin: np.ndarray              # (3,) world point of plane coordinate (0, 0)
    u: np.ndarray                   # (3,) unit, world direction of the u axis
    v: np.ndarray                   # (3,) unit, world direction of the v axis
    normal: np.ndarray              # (3,) unit, outward

    @property
    def area(self) -> float:
        return float(self.polygon.area)

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        """(n, 3) world points of plane coordinates uv (n, 2)."""
        uv = np.atleast_2d(uv)
        return self.origin + uv[:, :1] * self.u + uv[:, 1:2] * self.v


@dataclass(frozen=True)
class LinePrimitive:
    id: int
    regions: tuple[int, int]
    p0: np.ndarray                  # (3,) world
    p1: np.ndarray                  # (3,) world
    normal: np.ndarray              # (3,) unit, average of the two region normals
    normals: tuple[np.ndarray, np.ndarray]
    theta_deg: float                # dihedral angle through free space

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))


@dataclass(frozen=True)
class PointPrimitive:
    id: int
    region: int
    position: np.ndarray            # (3,) world
    normal: np.ndarray              # (3,) unit
    area: float                     # m^2 the point stands for


@dataclass(frozen=True)
class Primitives:
    polygons: list[PolygonPrimitive] = field(default_factory=list)
    lines: list[LinePrimitive] = field(default_factory=list)
    points: list[PointPrimitive] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)     # reasons for regions that gave nothing

    def counts(self) -> dict:
        return {"polygons": len(self.polygons), "lines": len(self.lines), "points": len(self.points),
                "skipped": len(self.skipped)}


def plane_frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) unit axes of a plane: u horizontal (east on horizontal planes), v = n x u."""
    n = normal / np.linalg.norm(normal)
    u = np.cross([0.0, 0.0, 1.0], n)
    if np.linalg.norm(u) < 1e-6:
        u = np.array([1.0, 0.0, 0.0]) if n[2] > 0 else np.array([-1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return u, v


def dihedral_theta(n1: np.ndarray, n2: np.ndarray, convex: bool) -> float:
    """Angle (deg) between two faces with unit normals n1, n2, measured through free space."""
    phi = np.degrees(np.arccos(np.clip(n1 @ n2, -1.0, 1.0)))
    return float(180.0 + phi if convex else 180.0 - phi)


def _trace_polygons(tris2d: np.ndarray) -> list[Polygon]:
    """Union of 2D triangles (m, 3, 2) into polygons with holes."""
    polys = shapely.polygons(np.concatenate([tris2d, tris2d[:, :1]], axis=1))
    polys = polys[shapely.area(polys) > 1e-12]
    merged = shapely.union_all(shapely.buffer(polys, 1e-6, join_style="mitre")).buffer(-1e-6, join_style="mitre")
    merged = shapely.simplify(merged, 1e-4)
    geoms = merged.geoms if isinstance(merged, MultiPolygon) else [merged]
    return [g for g in geoms if isinstance(g, Polygon) and not g.is_empty]


def _region_polygons(seg: Segmentation, cfg: PrimitiveConfig) -> tuple[list[PolygonPrimitive], list[str]]:
    mesh = seg.mesh
    tris = mesh.vertices[mesh.faces]
    order = np.argsort(seg.labels, kind="stable")
    bounds = np.searchsorted(seg.labels[order], np.arange(seg.n_regions + 1))
    out, skipped = [], []
    for r in range(seg.n_regions):
        if seg.areas[r] < cfg.point_max_m2:
            continue
        n = seg.normals[r]
        u, v = plane_frame(n)
        o = seg.centroids[r]
        t = tris[order[bounds[r]:bounds[r + 1]]] - o
        t2 = np.stack([t @ u, t @ v], axis=-1)
        pieces = [p for p in _trace_polygons(t2) if p.area >= cfg.min_polygon_m2]
        if not pieces:
            skipped.append(f"region {r}: degenerate outline ({seg.areas[r]:.2f} m^2)")
            continue
        for p in pieces:
            out.append(PolygonPrimitive(len(out), r, p, o, u, v, n))
    return out, skipped


def _lines(seg: Segmentation, polygon_regions: set[int], cfg: PrimitiveConfig) -> list[LinePrimitive]:
    mesh = seg.mesh
    adj = mesh.face_adjacency
    edges = mesh.face_adjacency_edges
    la, lb = seg.labels[adj[:, 0]], seg.labels[adj[:, 1]]
    keep = (la != lb) & np.isin(la, list(polygon_regions)) & np.isin(lb, list(polygon_regions))
    pair = np.sort(np.c_[la[keep], lb[keep]], axis=1)
    edges = edges[keep]
    convex_edge = mesh.face_adjacency_convex[keep]
    out: list[LinePrimitive] = []
    if len(pair) == 0:
        return out
    keys, inv = np.unique(pair, axis=0, return_inverse=True)
    inv = inv.ravel()
    for k, (ra, rb) in enumerate(keys.tolist()):
        n1, n2 = seg.normals[ra], seg.normals[rb]
        d = np.cross(n1, n2)
        if np.linalg.norm(d) < np.sin(np.radians(5.0)):
            continue   # nearly coplanar neighbours: no edge worth a primitive
        d /= np.linalg.norm(d)
        e = mesh.vertices[edges[inv == k]]              # (m, 2, 3)
        base = e[0, 0]
        s = (e - base) @ d                              # (m, 2) positions along the line
        lo, hi = s.min(axis=1), s.max(axis=1)
        order = np.argsort(lo, kind="stable")
        runs, cur = [], [lo[order[0]], hi[order[0]]]
        for i in order[1:].tolist():
            if lo[i] <= cur[1] + cfg.line_gap_m:
                cur[1] = max(cur[1], hi[i])
            else:
                runs.append(cur)
                cur = [lo[i], hi[i]]
        runs.append(cur)
        # a point on the line: the mean of the edge vertices, projected onto the line through base
        mid = e.reshape(-1, 3).mean(axis=0)
        p_line = base + ((mid - base) - ((mid - base) @ d) * d)
        theta = dihedral_theta(n1, n2, bool(convex_edge[inv == k].mean() > 0.5))
        avg = (n1 + n2) / max(np.linalg.norm(n1 + n2), 1e-12)
        for a, b in runs:
            if b - a < cfg.min_line_m:
                continue
            out.append(LinePrimitive(len(out), (int(ra), int(rb)), p_line + a * d, p_line + b * d, avg,
                                     (n1, n2), theta))
    return out


def extract_primitives(seg: Segmentation, config: PrimitiveConfig = PrimitiveConfig()) -> Primitives:
    """Polygon, line and point primitives of a segmented proxy."""
    polygons, skipped = _region_polygons(seg, config)
    poly_regions = {p.region for p in polygons}
    lines = _lines(seg, poly_regions, config)
    points = []
    for r in np.flatnonzero(seg.areas < config.point_max_m2).tolist():
        points.append(PointPrimitive(len(points), r, seg.centroids[r], seg.normals[r], float(seg.areas[r])))
    prims = Primitives(polygons, lines, points, skipped)
    log.info("primitives: %s", prims.counts())
    return prims
