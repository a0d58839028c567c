"""A plan-level predictor of the model's quality, for sweeps that judge plans without flying them.

The plan's reconstructable fraction (the share of the site's surface samples with H >= HT) assumes that every
view ends up in the model. Structure-from-motion only ties together views that match: a plan whose views fall
into pieces that share little surface, or whose neighbours look from directions too far apart for feature
matching, registers one piece and loses the rest. The predictor therefore counts H over the views of the
largest piece of the plan's match graph (sgpg.reconstructability.viewgraph.match_graph: two views match when
each sees `link_overlap` of the smaller one's footprint and their optical axes are within `link_axis_deg`),
and gives beside it the share of views in that piece and the number of pieces.

The two settings were fixed before the predictor was measured against end-to-end scores (bench/experiments/
plan_predictor.py): 30% is sgpg-share's link overlap; 50 deg is the viewpoint change beyond which SIFT's
matching falls apart on real images (grids' nadir and 45 deg obliques must link, as they do in practice).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.geometry.camera import Camera
from sgpg.geometry.orientation import direction, world_from_cam
from sgpg.reconstructability.heuristic import HeuristicConfig, h_values, reconstructable_fraction, visibility
from sgpg.reconstructability.viewgraph import match_graph, pieces


@dataclass(frozen=True)
class PredictorConfig:
    link_overlap: float = 0.3
    link_axis_deg: float = 50.0


def _h(points, normals, positions, yaw, pitch, camera, dmax, hcfg, raycaster):
    R = np.transpose(world_from_cam(yaw, pitch), (0, 2, 1))
    table = visibility(points, normals, positions, R, camera, dmax, hcfg, raycaster)
    return table, h_values(table, dmax, hcfg)


def predict(points: np.ndarray, normals: np.ndarray, positions: np.ndarray, yaw: np.ndarray, pitch: np.ndarray,
            camera: Camera, dmax: float, hcfg: HeuristicConfig, raycaster=None,
            cfg: PredictorConfig = PredictorConfig(), H_out: list | None = None) -> dict:
    """The predictor's terms for views (positions (m, 3), yaw and pitch in radians) over surface samples
    (points, normals (n, 3), equal areas): reconstructable (every view), registrable_share (views in the
    largest piece), pieces, and predicted (reconstructable with the largest piece's views only). H_out, when
    given, receives H of every sample over every view."""
    if len(positions) == 0 or len(points) == 0:
        return {"reconstructable": 0.0, "registrable_share": 0.0, "pieces": 0, "predicted": 0.0}
    table, H = _h(points, normals, positions, yaw, pitch, camera, dmax, hcfg, raycaster)
    if H_out is not None:
        H_out.append(H)
    areas = np.full(len(points), 1.0 / len(points))
    graph = match_graph(table, areas, direction(yaw, pitch), cfg.link_overlap, cfg.link_axis_deg)
    n_pieces, label = pieces(graph, 1)
    main = label == np.bincount(label).argmax()
    H_main = H if main.all() else _h(points, normals, positions[main], yaw[main], pitch[main], camera, dmax, hcfg,
                                     raycaster)[1]
    return {"reconstructable": reconstructable_fraction(H, hcfg), "registrable_share": float(main.mean()),
            "pieces": int(n_pieces), "predicted": reconstructable_fraction(H_main, hcfg)}
