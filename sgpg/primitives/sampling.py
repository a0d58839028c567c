"""Target and sample points on primitives (section 3.2.1).

Polygons: a grid in the polygon's 2D enveloping rectangle with forward spacing (1 - B) w GSD along
u (the image width runs along u: horizontal on walls, east on flat roofs) and side spacing
(1 - A) h GSD along v. The grid runs edge to edge: its first and last rows lie on the rectangle's
borders and its spacing is the nominal one or slightly less (never more, so the overlap is never
below the preset). Points inside the polygon or on its boundary are kept; a polygon too small for
any grid point gets one point at its representative point. Edge rows matter: the line model
(sgpg.reconstructability.overlap) shows that with them the edge strips of polygons are reconstructable for dihedral
angles of 90-330 deg at 50% overlap, against 175-240 deg with a grid centred half a spacing in.
Lines: points every forward spacing or less along the line, end to end; a line shorter than one
spacing gives its centre.
Points: the primitive itself. Targets and samples coincide on polygons and lines (the paper turns
targets into sample points); each carries its normal and the area it stands for (A_s in Eq. 5):
a polygon's area shared among its points, a line's length share times `line_width_m`, a point
primitive's region area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
import trimesh

from sgpg.errors import InputError
from sgpg.geometry.camera import Camera
from sgpg.parsing import check_gsd_overlap
from sgpg.primitives.extract import Primitives

POLYGON, LINE, POINT, GRID = 0, 1, 2, 3
KIND_NAMES = {POLYGON: "polygon", LINE: "line", POINT: "point", GRID: "grid"}   # grid: baseline planners


@dataclass(frozen=True)
class SamplingConfig:
    gsd_m: float
    forward: float = 0.53          # B, along the image width
    side: float = 0.53             # A, along the image height
    line_width_m: float = 0.5      # the strip along an edge that a line sample stands for

    def __post_init__(self):
        check_gsd_overlap(self.gsd_m, self.forward, self.side)

    def spacing(self, camera: Camera) -> tuple[float, float]:
        """(forward, side) spacing in metres between neighbouring targets."""
        return camera.spacing(self.gsd_m, self.forward, self.side)


@dataclass(frozen=True)
class Samples:
    position: np.ndarray       # (n, 3) float, world ENU
    normal: np.ndarray         # (n, 3) float, unit
    area: np.ndarray           # (n,) float, m^2 each stands for
    kind: np.ndarray           # (n,) int: POLYGON | LINE | POINT
    primitive: np.ndarray      # (n,) int, primitive id within its kind
    u_axis: np.ndarray         # (n, 3) float, the direction the image width should follow

    def __len__(self) -> int:
        return len(self.area)

    def subset(self, mask: np.ndarray) -> "Samples":
        return Samples(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))

    def counts(self) -> dict:
        return {KIND_NAMES[k]: int((self.kind == k).sum()) for k in KIND_NAMES}


def edge_grid(lo: float, hi: float, step: float) -> np.ndarray:
    """Points from lo to hi inclusive at a spacing of at most `step` (one centre point if hi - lo < step)."""
    if hi - lo < step:
        return np.array([(lo + hi) / 2])
    n = int(np.ceil((hi - lo) / step - 1e-9)) + 1
    return np.linspace(lo, hi, n)


def sample_primitives(prims: Primitives, camera: Camera, config: SamplingConfig) -> Samples:
    """Targets/samples on every primitive, in the order polygons, lines, points."""
    su, sv = config.spacing(camera)
    pos, nor, area, kind, pid, uax = [], [], [], [], [], []
    for p in prims.polygons:
        xmin, ymin, xmax, ymax = p.polygon.bounds
        gu, gv = np.meshgrid(edge_grid(xmin, xmax, su), edge_grid(ymin, ymax, sv))
        uv = np.c_[gu.ravel(), gv.ravel()]
        uv = uv[shapely.intersects_xy(p.polygon.buffer(1e-6), uv[:, 0], uv[:, 1])]
        if len(uv) == 0:
            rp = p.polygon.representative_point()
            uv = np.array([[rp.x, rp.y]])
        k = len(uv)
        pos.append(p.to_world(uv))
        nor.append(np.tile(p.normal, (k, 1)))
        area.append(np.full(k, p.area / k))
        kind.append(np.full(k, POLYGON))
        pid.append(np.full(k, p.id))
        uax.append(np.tile(p.u, (k, 1)))
    for ln in prims.lines:
        L = ln.length
        t = edge_grid(0.0, L, su)
        d = (ln.p1 - ln.p0) / max(L, 1e-12)
        k = len(t)
        pos.append(ln.p0 + t[:, None] * d)
        nor.append(np.tile(ln.normal, (k, 1)))
        area.append(np.full(k, L / k * config.line_width_m))
        kind.append(np.full(k, LINE))
        pid.append(np.full(k, ln.id))
        # the image width runs along the edge when it is not vertical, else horizontally
        u = d if abs(d[2]) < 0.9 else np.cross([0.0, 0.0, 1.0], ln.normal)
        uax.append(np.tile(u / max(np.linalg.norm(u), 1e-12), (k, 1)))
    for pt in prims.points:
        pos.append(pt.position[None])
        nor.append(pt.normal[None])
        area.append(np.array([pt.area]))
        kind.append(np.array([POINT]))
        pid.append(np.array([pt.id]))
        uax.append(np.array([[1.0, 0.0, 0.0]]))
    if not pos:
        raise InputError("no primitives to sample: the proxy gave no polygons, lines or points")
    return Samples(np.concatenate(pos), np.concatenate(nor), np.concatenate(area), np.concatenate(kind),
                   np.concatenate(pid), np.concatenate(uax))


def drop_hidden(samples: Samples, raycaster) -> tuple[Samples, int]:
    """Remove samples enclosed in a closed solid of the proxy (e.g. on a large ground face that
    runs under a building, which face-level hiding cannot split). Returns (kept, number dropped)."""
    hidden = raycaster.inside_solid(samples.position + samples.normal * 1e-3, samples.normal)
    return samples.subset(~hidden), int(hidden.sum())


def sample_visible_surface(mesh: trimesh.Trimesh, per_m2: float, max_n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Uniform surface samples (points, normals) of a mesh of visible faces, seeded."""
    n = int(min(max_n, max(100, mesh.area * per_m2)))
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.asarray(pts), mesh.face_normals[face]
