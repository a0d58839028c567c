"""SGP-G's viewpoint selection (sections 3.2.2-3.2.4): V1, the polygon and line viewpoints (with two
more views per sample of a line whose dihedral angle the overlap model says is not reconstructable),
then V2, the submodular selection (Eq. 5) over the point-primitive candidates and, for polygon and
line samples V1 leaves unreconstructed, candidates tilted `alt_ring_deg` around their normal.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from sgpg.geometry.camera import Camera
from sgpg.geometry.orientation import world_from_cam
from sgpg.planners.context import Planned, PlannerContext, SelectionConfig, dmax
from sgpg.primitives.candidates import Geometry
from sgpg.primitives.sampling import KIND_NAMES, LINE, POINT, Samples
from sgpg.primitives.viewpoints import Viewpoints, cone_directions, place_viewpoints
from sgpg.reconstructability.heuristic import (
    ViewTable,
    h_values,
    visibility,
    visibility_grown,
)
from sgpg.reconstructability.overlap import line_reconstructable_range
from sgpg.reconstructability.submodular import select

log = logging.getLogger(__name__)


def cam_rotations(vp: Viewpoints) -> np.ndarray:
    """(n, 3, 3) cam_from_world rotations of the viewpoints."""
    return np.transpose(world_from_cam(vp.yaw, vp.pitch), (0, 2, 1))


@lru_cache(maxsize=32)
def line_range(camera: Camera, forward: float, side: float) -> tuple[float, float]:
    return line_reconstructable_range(camera, forward, side)


def extra_line_viewpoints(geo: Geometry, camera: Camera, cfg: SelectionConfig, lo: float, hi: float,
                           s: Samples | None = None) -> Viewpoints | None:
    """Two more viewpoints per sample of a non-reconstructable line, along its polygons' normals
    (samples s, the geometry's by default)."""
    lines = {l.id: l for l in geo.primitives.lines if not (lo < l.theta_deg < hi)}
    s = geo.samples if s is None else s
    sel = np.flatnonzero((s.kind == LINE) & np.isin(s.primitive, list(lines)))
    if len(sel) == 0:
        return None
    normals = np.concatenate([np.stack([lines[p].normals[0] for p in s.primitive[sel]]),
                              np.stack([lines[p].normals[1] for p in s.primitive[sel]])])
    idx = np.r_[sel, sel]
    pseudo = Samples(s.position[idx], normals, s.area[idx], s.kind[idx], s.primitive[idx], s.u_axis[idx])
    vp = place_viewpoints(pseudo, camera, geo.sdsm, geo.raycaster, cfg.geometry.viewpoints())
    return replace(vp, sample=idx[vp.sample], unplaceable=np.zeros(0, np.int64))


def alternative_candidates(geo: Geometry, camera: Camera, cfg: SelectionConfig, rows: np.ndarray,
                            s: Samples | None = None) -> Viewpoints | None:
    """Candidates for unreconstructable polygon/line samples: views tilted alt_ring_deg around n."""
    if len(rows) == 0:
        return None
    s = geo.samples if s is None else s
    vcfg = replace(cfg.geometry.viewpoints(), ring_step_deg=cfg.alt_ring_deg, max_angle_deg=cfg.alt_ring_deg,
                   n_azimuth=4)
    dirs = cone_directions(s.normal[rows], vcfg).reshape(-1, 3)
    idx = np.repeat(rows, 4)
    pseudo = Samples(s.position[idx], dirs, s.area[idx], s.kind[idx], s.primitive[idx], s.u_axis[idx])
    vp = place_viewpoints(pseudo, camera, geo.sdsm, geo.raycaster, replace(vcfg, max_angle_deg=0.0))
    return replace(vp, sample=idx[vp.sample], normal=s.normal[idx[vp.sample]], unplaceable=np.zeros(0, np.int64))


def selection_visibility(geo: Geometry, camera: Camera, cfg: SelectionConfig, s: Samples, vp: Viewpoints):
    return visibility(s.position, s.normal, vp.position, cam_rotations(vp), camera, dmax(camera, cfg), cfg.heuristic,
                      geo.raycaster)


@dataclass(frozen=True)
class SeenBy:
    """The visibility table of one sample set for any views (sgpg-share's partner and bridge passes)."""

    geo: Geometry
    camera: Camera
    cfg: SelectionConfig
    s: Samples

    def __call__(self, views: Viewpoints) -> ViewTable:
        return selection_visibility(self.geo, self.camera, self.cfg, self.s, views)

    def grown(self, table: ViewTable, n_old: int, views: Viewpoints) -> ViewTable:
        """The table of `views`, given `table` of their first n_old (only rows near the new views change)."""
        return visibility_grown(table, n_old, self.s.position, self.s.normal, views.position, cam_rotations(views),
                                self.camera, dmax(self.camera, self.cfg), self.cfg.heuristic, self.geo.raycaster)


def select_more(geo: Geometry, camera: Camera, cfg: SelectionConfig, s: Samples, v1: Viewpoints, t1, H1: np.ndarray,
                 cands: list, diag: dict, step) -> Viewpoints:
    """V1 and the views the submodular selection (Eq. 5) takes from the candidates for the samples
    V1 leaves unreconstructed."""
    cands = [c for c in cands if c is not None]
    cand = Viewpoints.concat(cands) if cands else None
    diag["candidates"] = 0 if cand is None else len(cand)
    if cand is None or len(cand) == 0:
        diag["submodular"] = {"selected": 0, "stop_reason": "no candidates"}
        return v1
    step("visibility of the candidates")
    tc = selection_visibility(geo, camera, cfg, s, cand)
    step("submodular selection")
    logbook, H = select(H1, s.area, t1, tc, len(cand), dmax(camera, cfg), cfg.heuristic, cfg.submodular)
    diag["submodular"] = {"selected": len(logbook.selected), "stop_reason": logbook.stop_reason,
                          "idle_views_taken_back": logbook.dropped_idle,
                          "eh": logbook.eh, "delta_h": logbook.delta_h, "recon_share": logbook.recon_share}
    diag["samples_reconstructable_v1"] = float((H1 >= cfg.heuristic.ht).mean())
    diag["samples_reconstructable_final"] = float((H >= cfg.heuristic.ht).mean())
    v2 = cand.subset(np.array(logbook.selected, dtype=np.int64))
    return Viewpoints.concat([v1, v2])


def v1_state(geo: Geometry, camera: Camera, cfg: SelectionConfig, s: Samples, v1: Viewpoints, diag: dict, step):
    """The visibility table and H of the samples for V1, and which samples it leaves unreconstructed."""
    step("visibility of V1")
    t1 = selection_visibility(geo, camera, cfg, s, v1)
    H1 = h_values(t1, dmax(camera, cfg), cfg.heuristic)
    un = H1 < cfg.heuristic.ht
    diag["samples"] = len(s)
    diag["unrecon_after_v1"] = {KIND_NAMES[k]: int((un & (s.kind == k)).sum()) for k in KIND_NAMES}
    return t1, H1, un


def sgpg_viewpoints(ctx: PlannerContext, cfg: SelectionConfig) -> Planned:
    """The paper's method: V1 (polygons + lines, with extra line views) and V2 (submodular over point
    candidates and the tilted alternatives)."""
    geo, camera, step, diag = ctx.geometry, ctx.camera, ctx.step, {}
    vp = geo.viewpoints
    s = geo.samples
    lo, hi = line_range(camera, cfg.geometry.forward, cfg.geometry.side)
    diag["line_theta_range_deg"] = [lo, hi]
    v1 = vp.subset(vp.kind != POINT)
    extra = extra_line_viewpoints(geo, camera, cfg, lo, hi)
    if extra is not None:
        v1 = Viewpoints.concat([v1, extra])
    diag["extra_line_viewpoints"] = 0 if extra is None else len(extra)
    t1, H1, un = v1_state(geo, camera, cfg, s, v1, diag, step)
    alt = alternative_candidates(geo, camera, cfg, np.flatnonzero(un & (s.kind != POINT)))
    return Planned(select_more(geo, camera, cfg, s, v1, t1, H1, [vp.subset(vp.kind == POINT), alt], diag, step), diag)


def v1_viewpoints(ctx: PlannerContext, cfg: SelectionConfig) -> Planned:
    """sgpg-v1: the paper's polygon and line views only, no extra line views and no V2 (its overlap study)."""
    vp = ctx.geometry.viewpoints
    return Planned(vp.subset(vp.kind != POINT))
