"""The `sgpg-share` planner (beyond the paper): one target grid per facade, one selection over every
other candidate, then the stereo partners the dense stage needs and a view graph SfM can register.

V1 is the views of the facades' shared polygon targets (sgpg.planners.facades); one submodular selection
(the same Eq. 5 and stop rule as `sgpg`, with its own stop `share.lam`) then takes, for the samples V1
leaves unreconstructed, from every other candidate at once. Two passes follow (sgpg.planners.partners):
stereo partners for the views that lack them, and bridges while the match graph falls into pieces.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sgpg.planners.context import Planned, PlannerContext
from sgpg.planners.facades import ShareSettings, shared_polygon_samples
from sgpg.planners.partners import bridged, with_partners
from sgpg.planners.selection import (
    SeenBy,
    alternative_candidates,
    extra_line_viewpoints,
    line_range,
    select_more,
    v1_state,
)
from sgpg.primitives.sampling import LINE, POINT, POLYGON, Samples
from sgpg.primitives.viewpoints import place_viewpoints
from sgpg.site.area import in_targets


def share_viewpoints(ctx: PlannerContext, cfg: ShareSettings) -> Planned:
    """sgpg-share: V1 is the views of the facades' shared polygon targets (sgpg.planners.facades); one submodular
    selection then takes, for the samples V1 leaves unreconstructed, from every other candidate: the
    line samples' own views, the extra views of lines the overlap model rejects, the point views, the
    views of sample-only polygon points and the tilted alternatives."""
    geo, camera, step, diag = ctx.geometry, ctx.camera, ctx.step, {}
    poly, is_target, groups = shared_polygon_samples(geo.primitives, camera, cfg.geometry.sampling(), cfg.share)
    hidden = geo.raycaster.inside_solid(poly.position + poly.normal * 1e-3, poly.normal)
    keep = ~hidden if ctx.site.area is None else ~hidden & in_targets(poly.position, ctx.site.area.targets)
    poly, is_target = poly.subset(keep), is_target[keep]
    rest = geo.samples.subset(geo.samples.kind != POLYGON)
    s = Samples(*(np.concatenate([getattr(poly, f), getattr(rest, f)]) for f in Samples.__dataclass_fields__))
    target = np.r_[is_target, np.zeros(len(rest), bool)]
    diag["share"] = {"polygons": len(geo.primitives.polygons), "facades": len(groups),
                     "largest_facade": max(len(f.members) for f in groups), "targets": int(target.sum()),
                     "sample_only": int((~is_target).sum()), "hidden": int(hidden.sum())}
    vcfg = cfg.geometry.viewpoints()
    seen_by = SeenBy(geo, camera, cfg, s)
    v1 = place_viewpoints(s, camera, geo.sdsm, geo.raycaster, vcfg, mask=target)
    if cfg.share.most_partners > 0 and cfg.share.early_partners:
        step("stereo partners of V1")
        v1 = with_partners(geo, cfg, s, v1, seen_by, diag, "partners_v1")
    t1, H1, un = v1_state(geo, camera, cfg, s, v1, diag, step)
    lo, hi = line_range(camera, cfg.geometry.forward, cfg.geometry.side)
    diag["line_theta_range_deg"] = [lo, hi]
    # the line and point samples' own views were placed by the geometry stage: reuse them, renumbered
    # into s (rest follows the polygon samples); only the sample-only polygon points are placed here
    rest_row = np.cumsum(geo.samples.kind != POLYGON) - 1 + len(poly)
    placed = replace(geo.viewpoints.subset(geo.viewpoints.kind != POLYGON), unplaceable=np.zeros(0, np.int64))
    placed = replace(placed, sample=rest_row[placed.sample])
    lone = un & ~target & (s.kind == POLYGON)
    cands = [place_viewpoints(s, camera, geo.sdsm, geo.raycaster, vcfg, mask=lone) if lone.any() else None,
             placed.subset((placed.kind == LINE) & un[placed.sample]),
             extra_line_viewpoints(geo, camera, cfg, lo, hi, s),
             placed.subset(placed.kind == POINT),
             alternative_candidates(geo, camera, cfg, np.flatnonzero(un & (s.kind != POINT)), s)]
    cands = [c if c is None else replace(c, unplaceable=np.zeros(0, np.int64)) for c in cands]
    own_stop = replace(cfg, submodular=replace(cfg.submodular, lam=cfg.share.lam))
    vp = select_more(geo, camera, own_stop, s, v1, t1, H1, cands, diag, step)
    if cfg.share.most_partners > 0:
        step("stereo partners")
        vp = with_partners(geo, cfg, s, vp, seen_by, diag)
    if cfg.share.bridge:
        step("view graph")
        vp = bridged(geo, cfg, s, vp, seen_by, diag)
    return Planned(replace(vp, unplaceable=v1.unplaceable), diag)
