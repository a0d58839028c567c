"""View sharing for the `sgpg-share` planner (beyond the paper): polygon targets over facades, not polygons.

The paper lays a target grid edge to edge over each polygon's enveloping rectangle, so a polygon a
little wider than one spacing costs two columns of views, and a facade that the segmentation split
into five pieces costs five grids. Here neighbouring, nearly coplanar polygons form a *facade*, and
one grid (the paper's spacing, edge to edge, never wider) runs over the facade's outline in the
frame of its largest polygon. Grouping grows from the largest unassigned polygon (the seed) and
takes a polygon when its normal is within `max_angle_deg` of the seed's, all its corners are within
`max_offset_m` of the seed's plane and its outline (projected onto that plane) is within `max_gap_m`
of the facade so far; measuring against the seed, not the last member, keeps a curved surface from
chaining into one facade. Each grid point inside the facade is lifted along the seed's normal onto
the member polygon it falls in and takes that member's normal, so H is judged on the real surface.
A member that no grid point falls in gets one sample at its representative point that is a sample
only (no viewpoint of its own): the selection (sgpg.planners.selection.share_viewpoints) gives it a view if
the shared views leave it unreconstructed. A sample stands for its member's area shared among the
member's samples (A_s of Eq. 5).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from sgpg.errors import InputError
from sgpg.geometry.camera import Camera
from sgpg.options import opt
from sgpg.planners.context import SelectionConfig
from sgpg.planners.reverse_pass import PruneConfig
from sgpg.primitives.extract import PolygonPrimitive, Primitives
from sgpg.primitives.sampling import POLYGON, Samples, SamplingConfig, edge_grid

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ShareConfig:
    max_angle_deg: float = opt(10.0, "sgpg-share: polygons whose normals are within this angle of a facade's "
                               "largest polygon share its targets, deg")
    max_offset_m: float = opt(1.0, "sgpg-share: ... with every corner at most this far from its plane, m")
    max_gap_m: float = opt(0.5, "sgpg-share: ... and an outline at most this far from the facade's, m")
    min_partners: int = opt(2, "sgpg-share: a view with fewer stereo partners on its own target (the dense stage's "
                            "pair rules; it keeps a depth where 2 agree) gets the views it lacks, turned "
                            "+-partner_deg (then +-2 partner_deg) about its target")
    level_partners: int = opt(3, "sgpg-share: a view within level_deg of level (it sees its wall and the ground at a "
                              "grazing angle: the weakest for matching and stereo) wants at least this many partners "
                              "(0: min_partners, as any view)")
    level_deg: float = opt(20.0, "sgpg-share: ... views whose pitch is within this angle of level, deg")
    early_partners: bool = opt(False, "sgpg-share: V1's views get their stereo partners before the selection, so that "
                               "it counts what they see (then the selected views get theirs)")
    shared_partners: bool = opt(False, "sgpg-share: the partners are the fewest turned views that give every lonely "
                                "view what it lacks (a greedy cover: one turned view serves each view whose target it "
                                "sees within the pair rules) instead of each view's own")
    partner_deg: float = opt(12.0, "sgpg-share: the parallax of an added stereo partner, deg")
    bridge: bool = opt(True, "sgpg-share: join the pieces of the view graph SfM can match with tilted views",
                       negate="no-share-bridge")
    link_overlap: float = opt(0.3, "sgpg-share: two views match when each sees this share of the smaller footprint")
    link_axis_deg: float = opt(30.0, "sgpg-share: ... and their optical axes are within this angle, deg")
    lam: float = opt(0.9, "sgpg-share: its one selection stops when this share of the samples the facade views leave "
                     "unreconstructed is reconstructable (sgpg's own is plan.planner.submodular.lam)")
    links: int = opt(1, "sgpg-share: the bridges join the view graph until every piece is tied to the rest by at "
                     "least this many links (1: connected; 2: no link is the only one, so one pair SIFT fails "
                     "to match cannot cut a piece off)")
    grid: str = opt("edge", "sgpg-share: facade grid: edge (first and last rows on the outline's borders, the "
                    "paper's) or centred (as few rows as the spacing allows, centred)", choices=("edge", "centred"))

    @property
    def most_partners(self) -> int:
        """The most stereo partners any view wants (0: the partner pass is off)."""
        return max(self.min_partners, self.level_partners)

    def __post_init__(self):
        if not 0.0 <= self.max_angle_deg <= 45.0:
            raise InputError(f"share max_angle_deg must be in [0, 45], got {self.max_angle_deg}")
        if not 0.0 <= self.max_offset_m <= 10.0:
            raise InputError(f"share max_offset_m must be in [0, 10] m, got {self.max_offset_m}")
        if not 0.0 <= self.max_gap_m <= 10.0:
            raise InputError(f"share max_gap_m must be in [0, 10] m, got {self.max_gap_m}")
        if not 0 <= self.min_partners <= 4:
            raise InputError(f"share min_partners must be in [0, 4], got {self.min_partners}")
        if not 0 <= self.level_partners <= 4:
            raise InputError(f"share level_partners must be in [0, 4], got {self.level_partners}")
        if not 0.0 < self.level_deg <= 90.0:
            raise InputError(f"share level_deg must be in (0, 90], got {self.level_deg}")
        if not 2.0 <= self.partner_deg <= 35.0:
            raise InputError(f"share partner_deg must be in [2, 35], got {self.partner_deg}")
        if not 0.0 < self.link_overlap <= 1.0 or not 0.0 < self.link_axis_deg <= 90.0:
            raise InputError(f"share link_overlap must be in (0, 1] and link_axis_deg in (0, 90], got "
                             f"{self.link_overlap}, {self.link_axis_deg}")
        if not 0.0 < self.lam <= 1.0:
            raise InputError(f"share lam must be in (0, 1], got {self.lam}")
        if self.links not in (1, 2):
            raise InputError(f"share links must be 1 or 2, got {self.links}")
        if self.grid not in ("edge", "centred"):
            raise InputError(f"share grid must be edge or centred, got {self.grid!r}")


@dataclass(frozen=True)
class ShareSettings(SelectionConfig):
    """What sgpg-share reads: the selection's settings, its own, and the stereo pair rules its partners are
    judged by."""

    share: ShareConfig
    prune: PruneConfig


@dataclass(frozen=True)
class Facade:
    seed: PolygonPrimitive            # its frame (origin, u, v, normal) is the facade's
    members: tuple[PolygonPrimitive, ...]
    outlines: tuple[Polygon, ...]     # each member projected into the seed's frame

    @property
    def outline(self):
        return shapely.union_all(self.outlines)


def _corners(p: PolygonPrimitive) -> np.ndarray:
    """(k, 3) world corners of a polygon's exterior and holes."""
    rings = [np.asarray(p.polygon.exterior.coords)] + [np.asarray(r.coords) for r in p.polygon.interiors]
    return p.to_world(np.vstack(rings))


def _project(p: PolygonPrimitive, seed: PolygonPrimitive) -> Polygon:
    """Polygon p in the seed's plane frame (orthogonal projection)."""
    def ring(coords):
        w = p.to_world(np.asarray(coords)) - seed.origin
        return np.c_[w @ seed.u, w @ seed.v]

    poly = Polygon(ring(p.polygon.exterior.coords), [ring(r.coords) for r in p.polygon.interiors])
    return poly if poly.is_valid else poly.buffer(0)


def _fits(p: PolygonPrimitive, seed: PolygonPrimitive, cos_max: float, cfg: ShareConfig) -> bool:
    if float(p.normal @ seed.normal) < cos_max:
        return False
    return float(np.abs((_corners(p) - seed.origin) @ seed.normal).max()) <= cfg.max_offset_m


def facades(polygons: list[PolygonPrimitive], cfg: ShareConfig) -> list[Facade]:
    """Polygons grouped into facades (largest seed first; every polygon in exactly one facade)."""
    order = sorted(range(len(polygons)), key=lambda i: (-polygons[i].area, polygons[i].id))
    free = set(order)
    cos_max = float(np.cos(np.radians(cfg.max_angle_deg)))
    out = []
    for s in order:
        if s not in free:
            continue
        free.discard(s)
        seed = polygons[s]
        cands = [i for i in order if i in free and _fits(polygons[i], seed, cos_max, cfg)]
        proj = {i: _project(polygons[i], seed) for i in cands}
        members, outlines = [s], [_project(seed, seed)]
        grown = True
        while grown:
            grown = False
            hull = shapely.union_all(outlines)
            for i in cands:
                if i in free and proj[i].distance(hull) <= cfg.max_gap_m:
                    free.discard(i)
                    members.append(i)
                    outlines.append(proj[i])
                    grown = True
        out.append(Facade(seed, tuple(polygons[i] for i in members), tuple(outlines)))
    return out


def _lift(uv: np.ndarray, seed: PolygonPrimitive, member: PolygonPrimitive) -> np.ndarray:
    """World points of seed-frame points uv moved along the seed's normal onto the member's plane."""
    p0 = seed.to_world(uv)
    t = -((p0 - member.origin) @ member.normal) / max(float(seed.normal @ member.normal), 1e-6)
    return p0 + t[:, None] * seed.normal


def centred_grid(lo: float, hi: float, step: float) -> np.ndarray:
    """The fewest points at a spacing of at most `step` whose cells of that spacing cover [lo, hi], centred."""
    n = max(1, int(np.ceil((hi - lo) / step - 1e-9)))
    return lo + (np.arange(n) + 0.5) * (hi - lo) / n


def facade_samples(f: Facade, su: float, sv: float, grid_1d=edge_grid) -> tuple[list, np.ndarray]:
    """The facade's samples as (positions, normals, areas, primitive ids, u axes) arrays and a bool
    array: True for targets (grid points), False for sample-only representative points."""
    xmin, ymin, xmax, ymax = f.outline.bounds
    gu, gv = np.meshgrid(grid_1d(xmin, xmax, su), grid_1d(ymin, ymax, sv))
    grid = np.c_[gu.ravel(), gv.ravel()]
    free = np.ones(len(grid), bool)
    parts, target = [], []
    for m, outline in zip(f.members, f.outlines):
        inside = free & shapely.intersects_xy(outline.buffer(1e-6), grid[:, 0], grid[:, 1])
        free &= ~inside
        if inside.any():
            uv, is_target = grid[inside], True
        else:
            w = m.to_world(np.array([m.polygon.representative_point().coords[0]])) - f.seed.origin
            uv, is_target = np.c_[w @ f.seed.u, w @ f.seed.v], False
        k = len(uv)
        parts.append((_lift(uv, f.seed, m), np.tile(m.normal, (k, 1)), np.full(k, m.area / k), np.full(k, m.id),
                      np.tile(f.seed.u, (k, 1))))
        target.append(np.full(k, is_target))
    return parts, np.concatenate(target)


def shared_polygon_samples(prims: Primitives, camera: Camera, scfg: SamplingConfig,
                           cfg: ShareConfig) -> tuple[Samples, np.ndarray, list[Facade]]:
    """Polygon samples over facades: (samples, is_target (n,) bool, the facades)."""
    su, sv = scfg.spacing(camera)
    groups = facades(list(prims.polygons), cfg)
    cols: list[list] = [[], [], [], [], []]
    targets = []
    for f in groups:
        parts, is_target = facade_samples(f, su, sv, edge_grid if cfg.grid == "edge" else centred_grid)
        for part in parts:
            for c, a in zip(cols, part):
                c.append(a)
        targets.append(is_target)
    if not targets:
        raise InputError("no polygon primitives to share targets over")
    pos, nor, area, pid, uax = (np.concatenate(c) for c in cols)
    samples = Samples(pos, nor, area, np.full(len(area), POLYGON), pid.astype(np.int64), uax)
    log.info("view sharing: %d polygons in %d facades, %d targets and %d sample-only points", len(prims.polygons),
             len(groups), int(np.concatenate(targets).sum()), int((~np.concatenate(targets)).sum()))
    return samples, np.concatenate(targets), groups
