"""SGP-G's viewpoint selection (sections 3.2.2-3.2.4): V1, the polygon and line viewpoints (with two
more views per sample of a line whose dihedral angle the overlap model says is not reconstructable),
then V2, the submodular selection (Eq. 5) over the point-primitive candidates and, for polygon and
line samples V1 leaves unreconstructed, candidates tilted `alt_ring_deg` around their normal.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from sgpg.camera import Camera
from sgpg.geometry_stage import Geometry
from sgpg.heuristic import h_values, visibility
from sgpg.orientation import world_from_cam, yaw_pitch_of
from sgpg.overlap import line_reconstructable_range
from sgpg.sampling import KIND_NAMES, LINE, POINT, POLYGON, Samples
from sgpg.share import shared_polygon_samples
from sgpg.submodular import select
from sgpg.viewpoints import Viewpoints, cone_directions, place_viewpoints, valid_views

if TYPE_CHECKING:
    from sgpg.planner import PlanConfig

log = logging.getLogger(__name__)


def cam_rotations(vp: Viewpoints) -> np.ndarray:
    """(n, 3, 3) cam_from_world rotations of the viewpoints."""
    return np.transpose(world_from_cam(vp.yaw, vp.pitch), (0, 2, 1))


@lru_cache(maxsize=32)
def _line_range(camera: Camera, forward: float, side: float) -> tuple[float, float]:
    return line_reconstructable_range(camera, forward, side)


def _extra_line_viewpoints(geo: Geometry, camera: Camera, cfg: PlanConfig, lo: float, hi: float,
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


def _alternative_candidates(geo: Geometry, camera: Camera, cfg: PlanConfig, rows: np.ndarray,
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


def _visibility(geo: Geometry, camera: Camera, cfg: PlanConfig, s: Samples, vp: Viewpoints):
    dmax = cfg.heuristic.dmax_factor * camera.distance_for_gsd(cfg.geometry.gsd_m)
    return visibility(s.position, s.normal, vp.position, cam_rotations(vp), camera, dmax, cfg.heuristic,
                      geo.raycaster)


def _select_more(geo: Geometry, camera: Camera, cfg: PlanConfig, s: Samples, v1: Viewpoints, t1, H1: np.ndarray,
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
    tc = _visibility(geo, camera, cfg, s, cand)
    step("submodular selection")
    dmax = cfg.heuristic.dmax_factor * camera.distance_for_gsd(cfg.geometry.gsd_m)
    logbook, H = select(H1, s.area, t1, tc, len(cand), dmax, cfg.heuristic, cfg.submodular)
    diag["submodular"] = {"selected": len(logbook.selected), "stop_reason": logbook.stop_reason,
                          "idle_views_taken_back": logbook.dropped_idle,
                          "eh": logbook.eh, "delta_h": logbook.delta_h, "recon_share": logbook.recon_share}
    diag["samples_reconstructable_v1"] = float((H1 >= cfg.heuristic.ht).mean())
    diag["samples_reconstructable_final"] = float((H >= cfg.heuristic.ht).mean())
    v2 = cand.subset(np.array(logbook.selected, dtype=np.int64))
    return Viewpoints.concat([v1, v2])


def _v1_state(geo: Geometry, camera: Camera, cfg: PlanConfig, s: Samples, v1: Viewpoints, diag: dict, step):
    """The visibility table and H of the samples for V1, and which samples it leaves unreconstructed."""
    step("visibility of V1")
    t1 = _visibility(geo, camera, cfg, s, v1)
    H1 = h_values(t1, cfg.heuristic.dmax_factor * camera.distance_for_gsd(cfg.geometry.gsd_m), cfg.heuristic)
    un = H1 < cfg.heuristic.ht
    diag["samples"] = len(s)
    diag["unrecon_after_v1"] = {KIND_NAMES[k]: int((un & (s.kind == k)).sum()) for k in KIND_NAMES}
    return t1, H1, un


def sgpg_viewpoints(geo: Geometry, camera: Camera, cfg: PlanConfig, diag: dict, step=None) -> Viewpoints:
    """V1 (polygons + lines, with extra line views) and V2 (submodular over point candidates).

    step(label): called as each sub-step starts (progress)."""
    step = step or (lambda label: None)
    vp = geo.viewpoints
    s = geo.samples
    lo, hi = _line_range(camera, cfg.geometry.forward, cfg.geometry.side)
    diag["line_theta_range_deg"] = [lo, hi]
    v1 = vp.subset(vp.kind != POINT)
    extra = _extra_line_viewpoints(geo, camera, cfg, lo, hi)
    if extra is not None:
        v1 = Viewpoints.concat([v1, extra])
    diag["extra_line_viewpoints"] = 0 if extra is None else len(extra)
    t1, H1, un = _v1_state(geo, camera, cfg, s, v1, diag, step)
    alt = _alternative_candidates(geo, camera, cfg, np.flatnonzero(un & (s.kind != POINT)))
    return _select_more(geo, camera, cfg, s, v1, t1, H1, [vp.subset(vp.kind == POINT), alt], diag, step)


def share_viewpoints(geo: Geometry, camera: Camera, cfg: PlanConfig, diag: dict, step=None) -> Viewpoints:
    """sgpg-share: V1 is the views of the facades' shared polygon targets (sgpg.share); one submodular
    selection then takes, for the samples V1 leaves unreconstructed, from every other candidate: the
    line samples' own views, the extra views of lines the overlap model rejects, the point views, the
    views of sample-only polygon points and the tilted alternatives."""
    step = step or (lambda label: None)
    poly, is_target, groups = shared_polygon_samples(geo.primitives, camera, cfg.geometry.sampling(), cfg.share)
    hidden = geo.raycaster.inside_solid(poly.position + poly.normal * 1e-3, poly.normal)
    poly, is_target = poly.subset(~hidden), is_target[~hidden]
    rest = geo.samples.subset(geo.samples.kind != POLYGON)
    s = Samples(*(np.concatenate([getattr(poly, f), getattr(rest, f)]) for f in Samples.__dataclass_fields__))
    target = np.r_[is_target, np.zeros(len(rest), bool)]
    diag["share"] = {"polygons": len(geo.primitives.polygons), "facades": len(groups),
                     "largest_facade": max(len(f.members) for f in groups), "targets": int(target.sum()),
                     "sample_only": int((~is_target).sum()), "hidden": int(hidden.sum())}
    vcfg = cfg.geometry.viewpoints()
    v1 = place_viewpoints(s, camera, geo.sdsm, geo.raycaster, vcfg, mask=target)
    t1, H1, un = _v1_state(geo, camera, cfg, s, v1, diag, step)
    lo, hi = _line_range(camera, cfg.geometry.forward, cfg.geometry.side)
    diag["line_theta_range_deg"] = [lo, hi]
    own = un & ~target & (s.kind != POINT)
    cands = [place_viewpoints(s, camera, geo.sdsm, geo.raycaster, vcfg, mask=own) if own.any() else None,
             _extra_line_viewpoints(geo, camera, cfg, lo, hi, s),
             place_viewpoints(s, camera, geo.sdsm, geo.raycaster, vcfg, mask=s.kind == POINT)
             if (s.kind == POINT).any() else None,
             _alternative_candidates(geo, camera, cfg, np.flatnonzero(un & (s.kind != POINT)), s)]
    cands = [c if c is None else replace(c, unplaceable=np.zeros(0, np.int64)) for c in cands]
    vp = _select_more(geo, camera, cfg, s, v1, t1, H1, cands, diag, step)
    if cfg.share.min_partners > 0:
        step("stereo partners")
        vp = _with_partners(geo, camera, cfg, s, vp, diag)
    if cfg.share.bridge:
        step("view graph")
        vp = _bridged(geo, camera, cfg, s, vp, diag)
    return replace(vp, unplaceable=v1.unplaceable)


def match_graph(t, areas: np.ndarray, axes: np.ndarray, min_overlap: float, max_axis_deg: float):
    """(m, m) sparse bool: views that SfM can match: they see at least min_overlap of the smaller one's
    footprint (area of the samples each sees, table t) and their optical axes are within max_axis_deg."""
    from scipy import sparse

    r, k = np.nonzero(t.valid)
    inc = sparse.csr_matrix((areas[r], (r, t.view[r, k])), shape=(len(areas), len(axes)))
    shared = (inc.T @ (inc > 0)).tocoo()                     # shared[v, w] = area of v's samples w also sees
    foot = np.asarray(inc.sum(axis=0)).ravel()
    v, w = shared.row, shared.col
    ok = (v != w) & (shared.data >= min_overlap * np.minimum(foot[v], foot[w]))
    ok &= np.einsum("ij,ij->i", axes[v], axes[w]) >= np.cos(np.radians(max_axis_deg))
    return sparse.csr_matrix((np.ones(int(ok.sum()), bool), (v[ok], w[ok])), shape=(len(axes), len(axes)))


def _bridge_candidates(geo: Geometry, cfg: PlanConfig, vp: Viewpoints) -> Viewpoints:
    """Views of vp tilted +-20 and +-40 deg about their camera's right axis (about the target), valid ones."""
    vcfg = cfg.geometry.viewpoints()
    out = []
    for deg in (40.0, -40.0, 20.0, -20.0):
        cand = _turned(vp, deg, about="right")
        ok = valid_views(vp.target, cand, geo.sdsm, geo.raycaster, vcfg, vp.normal)
        got = vp.subset(ok)
        yaw, pitch = yaw_pitch_of(got.target - cand[ok], nadir_yaw=got.yaw)
        out.append(replace(got, position=cand[ok], yaw=yaw, pitch=pitch, adjusted=np.ones(len(got), bool)))
    return Viewpoints.concat(out)


def _bridged(geo: Geometry, camera: Camera, cfg: PlanConfig, s: Samples, vp: Viewpoints, diag: dict,
             rounds: int = 50) -> Viewpoints:
    """The views and, while the match graph (match_graph) falls into pieces, the tilted view of a smaller
    piece that matches views of both it and the largest piece (most matches first)."""
    from scipy.sparse.csgraph import connected_components

    sh = cfg.share
    added = []
    for _ in range(rounds):
        t = _visibility(geo, camera, cfg, s, vp)
        n_comp, label = connected_components(match_graph(t, s.area, vp.directions, sh.link_overlap, sh.link_axis_deg),
                                             directed=False)
        if n_comp == 1:
            break
        main = np.bincount(label).argmax()
        small = vp.subset(label != main)
        cand = _bridge_candidates(geo, cfg, small)
        if len(cand) == 0:
            break
        both = Viewpoints.concat([vp, cand])
        g = match_graph(_visibility(geo, camera, cfg, s, both), s.area, both.directions, sh.link_overlap,
                        sh.link_axis_deg).tocsr()[len(vp):, :len(vp)]
        g = g.tocoo()
        to_main = np.bincount(g.row, weights=label[g.col] == main, minlength=len(cand))
        to_own = np.bincount(g.row, weights=label[g.col] != main, minlength=len(cand))
        score = np.where((to_main > 0) & (to_own > 0), to_main + to_own, 0)
        if score.max() <= 0:
            break
        best = cand.subset(np.array([int(np.argmax(score))]))
        added.append(best)
        vp = Viewpoints.concat([vp, best])
    diag["share"]["bridges"] = {"added": len(added), "pieces_left": int(n_comp)}
    log.info("sgpg-share: %d bridge views, %d piece(s) of the match graph left", len(added), n_comp)
    return vp


def _turned(vp: Viewpoints, deg: float, about: str = "up") -> np.ndarray:
    """(n, 3) positions of the views turned by deg about their target, about each camera's up axis (the
    baseline runs along the image width, as a stereo pair wants) or its right axis (the view tilts
    between facing its surface and looking down or up at it)."""
    sight = vp.target - vp.position
    right = np.c_[np.cos(vp.yaw), -np.sin(vp.yaw), np.zeros(len(vp))]
    axis = np.cross(right, sight) if about == "up" else right
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    r = vp.position - vp.target
    a = np.radians(deg)
    rot = (r * np.cos(a) + np.cross(axis, r) * np.sin(a)
           + axis * np.einsum("ij,ij->i", axis, r)[:, None] * (1 - np.cos(a)))
    return vp.target + rot


def target_partners(t, vp: Viewpoints, pcfg) -> np.ndarray:
    """(m,) per view, the other views that see its own target sample (table t over the samples vp.sample
    points into) within the dense stage's pair rules: parallax at the target in [min, max]_parallax_deg
    and optical axes within max_axis_angle_deg."""
    rows = t.view[vp.sample]                                        # (m, K) views seeing each view's target
    ok = (rows >= 0) & (rows != np.arange(len(vp))[:, None])
    ray = vp.position - vp.target
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    par = np.degrees(np.arccos(np.clip(np.einsum("mkj,mj->mk", t.dirs[vp.sample], ray), -1.0, 1.0)))
    axes = vp.directions
    ax = np.einsum("mkj,mj->mk", axes[np.where(ok, rows, 0)], axes)
    ok &= (par >= pcfg.min_parallax_deg) & (par <= pcfg.max_parallax_deg)
    ok &= ax >= np.cos(np.radians(pcfg.max_axis_angle_deg))
    return ok.sum(axis=1)


def _with_partners(geo: Geometry, camera: Camera, cfg: PlanConfig, s: Samples, vp: Viewpoints, diag: dict) -> Viewpoints:
    """The views and, for each view with fewer than min_partners stereo partners on its own target
    (target_partners), one more turned partner_deg about its target (the first side that is valid)."""
    t = _visibility(geo, camera, cfg, s, vp)
    partners = target_partners(t, vp, cfg.prune)
    need = np.maximum(cfg.share.min_partners - partners, 0)
    lonely = vp.subset(need > 0)
    need = need[need > 0]
    vcfg = cfg.geometry.viewpoints()
    d = cfg.share.partner_deg
    added = []
    for deg in (d, -d, 2 * d, -2 * d):           # 2d keeps the widest pair of a view's two partners within 4 d
        todo = np.flatnonzero(need > 0)
        if len(todo) == 0:
            break
        cand = _turned(lonely.subset(todo), deg)
        ok = valid_views(lonely.target[todo], cand, geo.sdsm, geo.raycaster, vcfg, lonely.normal[todo])
        got = lonely.subset(todo[ok])
        yaw, pitch = yaw_pitch_of(got.target - cand[ok], nadir_yaw=got.yaw)
        added.append(replace(got, position=cand[ok], yaw=yaw, pitch=pitch, adjusted=np.ones(len(got), bool)))
        need[todo[ok]] -= 1
    add = Viewpoints.concat(added) if added else vp.subset(np.zeros(len(vp), bool))
    diag["share"]["partners"] = {"lonely": len(lonely), "added": len(add), "still_short": int((need > 0).sum())}
    log.info("sgpg-share: %d views had fewer than %d stereo partners, %d partners added", len(lonely),
             cfg.share.min_partners, len(add))
    return Viewpoints.concat([vp, add])
