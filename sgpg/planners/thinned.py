"""The `sgpg-global` planner (beyond the paper): the paper's views, less those the reverse pass
(sgpg.planners.reverse_pass) finds no sample needs, judged on the uniform samples the reconstructable
fraction is measured on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.planners.context import Planned, PlannerContext, SelectionConfig, dmax
from sgpg.planners.reverse_pass import PruneConfig, prune_views
from sgpg.planners.selection import cam_rotations, sgpg_viewpoints
from sgpg.primitives.sampling import KIND_NAMES, sample_visible_surface
from sgpg.reconstructability.heuristic import visibility


@dataclass(frozen=True)
class GlobalSettings(SelectionConfig):
    """What sgpg-global reads: the selection's settings, the reverse pass's, and the uniform samples."""

    prune: PruneConfig
    uniform_per_m2: float
    max_uniform: int
    seed: int


def global_viewpoints(ctx: PlannerContext, cfg: GlobalSettings) -> Planned:
    planned = sgpg_viewpoints(ctx, cfg)
    ctx.step("reverse pass")
    geo, camera, vp, diag = ctx.geometry, ctx.camera, planned.viewpoints, planned.diagnostics
    upts, unor = sample_visible_surface(geo.segmentation.mesh, cfg.uniform_per_m2, cfg.max_uniform, cfg.seed)
    reach = dmax(camera, cfg)
    table = visibility(upts, unor, vp.position, cam_rotations(vp), camera, reach, cfg.heuristic, geo.raycaster)
    res = prune_views(table, np.ones(len(upts)), vp.position, vp.directions, vp.target, reach, cfg.heuristic, cfg.prune)
    ht = cfg.heuristic.ht
    diag["reverse_pass"] = {"views_before": len(vp), "removed": len(res.order), "kept": int(res.keep.sum()),
                            "removed_by_kind": {KIND_NAMES[k]: int((vp.kind[~res.keep] == k).sum()) for k in KIND_NAMES},
                            "reconstructable_before": float((res.h_before >= ht).mean()),
                            "reconstructable_after": float((res.h_after >= ht).mean())}
    return Planned(vp.subset(res.keep), diag)
