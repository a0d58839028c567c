"""A plan-level predictor of the model's quality, for sweeps that judge plans without flying them.

The plan's reconstructable fraction (the share of the site's surface samples with H >= HT) assumes that every
view ends up in the model. Structure-from-motion only ties together views that match: a plan whose views fall
into pieces that share little surface, or whose neighbours look from directions too far apart for feature
matching, registers one piece and loses the rest. The predictor therefore counts H over the views of the
largest piece of the plan's match graph (sgpg.reconstructability.viewgraph.match_graph: two views match when
each sees `link_overlap` of the smaller one's footprint and their optical axes are within `link_axis_deg`),
and gives beside it the share of views in that piece and the number of pieces. `accurate` asks more: the chance
that the sample's best pair of those views (parallax up to 40 deg, what dense stereo pairs) triangulates it
within the evaluation's 0.1 m, its depth error Gaussian at a stereo matching error of 0.5 px (a first form,
counting a sample when that error was under 0.1 m, moved nothing on the runs it was first measured on): F at 0.1 m
counts points, not views, and a plan flown far (a coarse GSD) or with narrow baselines reconstructs them too
loosely to count. `accurate_dense` is the same with only the pairs the dense stage takes
(sgpg.reconstructability.pairs: parallax 4-35 deg, optical axes within 40 deg, a sideways baseline from one of
the two) of a view with two such partners on the sample (the dense stage's agreement rule): added after zhlp's
real-camera plans at 45-45 (neighbours about 40 deg apart, under the 40 deg cap but over dense stereo's 35)
scored F 12.6% where `accurate` said 96%; the runs it was then measured on are named in
bench/results/plan_predictor.json.

The settings were fixed before the predictor was measured against end-to-end scores (bench/experiments/
plan_predictor.py): 30% is sgpg-share's link overlap; 50 deg is the viewpoint change beyond which SIFT's
matching falls apart on real images (grids' nadir and 45 deg obliques must link, as they do in practice).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.geometry.camera import Camera
from sgpg.geometry.orientation import direction, world_from_cam
from sgpg.reconstructability.heuristic import (
    HeuristicConfig,
    h_values,
    pair_blocks,
    reconstructable_fraction,
    visibility,
)
from sgpg.reconstructability.pairs import PairRules, axes_within, sideways
from sgpg.reconstructability.viewgraph import match_graph, pieces


@dataclass(frozen=True)
class PredictorConfig:
    link_overlap: float = 0.3
    link_axis_deg: float = 50.0
    sigma_px: float = 0.5            # stereo matching error, px (SGBM's sub-pixel accuracy on textured surfaces)
    tolerance_m: float = 0.1         # the evaluation's F threshold
    parallax_cap_deg: float = 40.0   # wider pairs are not matched by dense stereo (its axis rule)
    dense_rules: PairRules = PairRules()     # accurate_dense: the dense stage's pair rules
    min_agree: int = 2                       # and its partners a reference needs (DenseConfig.min_agree)


def within(err: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Chance that a Gaussian depth error of 1-sigma err lands within the tolerance (0 where err is inf)."""
    from scipy.special import erf

    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(err), erf(tolerance_m / (np.sqrt(2.0) * np.maximum(err, 1e-12))), 0.0)


def triangulation_error(table, camera: Camera, sigma_px: float, cap_deg: float, rows: np.ndarray | None = None,
                        block: int = 512, axes: np.ndarray | None = None, rules: PairRules | None = None,
                        min_agree: int = 2) -> np.ndarray:
    """(n,) the smallest depth error a sample's best pair of views gives: the farther view's pixel footprint
    times sigma_px over the sine of their parallax (pairs up to cap_deg); inf with fewer than two views, and for
    the samples not in `rows` (all when None). With `rules` and the views' optical `axes` (m, 3) only the pairs
    the dense stage takes count (dense_pairs), and of those only the pairs of a view with `min_agree` partners
    on the sample (the dense stage keeps a depth where that many of a reference's neighbours agree). Samples are
    taken in heuristic.pair_blocks."""
    out = np.full(len(table.view), np.inf)
    f = 0.5 * (camera.fx + camera.fy)
    cap = np.radians(cap_deg)
    for r, cols, valid, ii, jj in pair_blocks(table, rows, block):
        d, dist = table.dirs[r[:, None], cols], table.dist[r[:, None], cols]
        par = np.arccos(np.clip(np.einsum("npd,npd->np", d[:, ii], d[:, jj]), -1.0, 1.0))
        err = np.maximum(dist[:, ii], dist[:, jj]) / f * sigma_px / np.maximum(np.sin(np.minimum(par, cap)), 1e-6)
        ok = valid[:, ii] & valid[:, jj] & (par <= cap)
        if rules is not None:
            ok &= dense_pairs(par, d * dist[:, :, None], axes[table.view[r[:, None], cols]], ii, jj, rules)
            ok &= agreed(ok, ii, jj, d.shape[1], min_agree)
        out[r] = np.where(ok, err, np.inf).min(axis=1)
    return out


def agreed(ok: np.ndarray, ii: np.ndarray, jj: np.ndarray, k: int, min_agree: int) -> np.ndarray:
    """(n, pairs) bool: the pairs `ok` of which one view has at least min_agree partners in `ok`."""
    member = np.zeros((len(ii), k))
    member[np.arange(len(ii)), ii] = member[np.arange(len(ii)), jj] = 1.0
    partners = ok.astype(float) @ member                                 # (n, k) partners of each view
    return (partners[:, ii] >= min_agree) | (partners[:, jj] >= min_agree)


def dense_pairs(par: np.ndarray, rel: np.ndarray, ax: np.ndarray, ii: np.ndarray, jj: np.ndarray,
                rules: PairRules) -> np.ndarray:
    """(n, pairs) bool: the pairs (ii, jj) of a block the dense stage takes by `rules` (the pair rules' own
    tests): parallax `par` (rad) in range, optical axes `ax` (n, k, 3) within the axis limit, and a sideways
    baseline from either view (view centres `rel` (n, k, 3) relative to the sample)."""
    deg = np.degrees(par)
    ok = (deg >= rules.min_parallax_deg) & (deg <= rules.max_parallax_deg) & axes_within(ax[:, ii], ax[:, jj], rules)
    from_i = sideways(rel[:, ii], ax[:, ii], rel[:, jj], rules)
    return ok & (from_i | sideways(rel[:, jj], ax[:, jj], rel[:, ii], rules))


def _h(points, normals, positions, yaw, pitch, camera, dmax, hcfg, raycaster):
    R = np.transpose(world_from_cam(yaw, pitch), (0, 2, 1))
    table = visibility(points, normals, positions, R, camera, dmax, hcfg, raycaster)
    return table, h_values(table, dmax, hcfg)


def predict(points: np.ndarray, normals: np.ndarray, positions: np.ndarray, yaw: np.ndarray, pitch: np.ndarray,
            camera: Camera, dmax: float, hcfg: HeuristicConfig, raycaster=None,
            cfg: PredictorConfig = PredictorConfig(), H_out: list | None = None, dense: bool = False) -> dict:
    """The predictor's terms for views (positions (m, 3), yaw and pitch in radians) over surface samples
    (points, normals (n, 3), equal areas): reconstructable (every view), registrable_share (views in the
    largest piece), pieces, predicted (reconstructable with the largest piece's views only) and accurate (of
    those, the expected share whose best pair triangulates within tolerance_m: triangulation_error, within), and
    with `dense` accurate_dense (the same over the dense stage's pairs; the planner does not ask for it). H_out,
    when given, receives H of every sample over every view."""
    if len(positions) == 0 or len(points) == 0:
        return {"reconstructable": 0.0, "registrable_share": 0.0, "pieces": 0, "predicted": 0.0, "accurate": 0.0} | \
            ({"accurate_dense": 0.0} if dense else {})
    table, H = _h(points, normals, positions, yaw, pitch, camera, dmax, hcfg, raycaster)
    if H_out is not None:
        H_out.append(H)
    areas = np.full(len(points), 1.0 / len(points))
    graph = match_graph(table, areas, direction(yaw, pitch), cfg.link_overlap, cfg.link_axis_deg)
    n_pieces, label = pieces(graph, 1)
    main = label == np.bincount(label).argmax()
    t_main, H_main = (table, H) if main.all() else _h(points, normals, positions[main], yaw[main], pitch[main], camera,
                                                      dmax, hcfg, raycaster)
    covered = H_main >= hcfg.ht                  # the error matters only where the sample is reconstructable
    rows = np.flatnonzero(covered)
    err = triangulation_error(t_main, camera, cfg.sigma_px, cfg.parallax_cap_deg, rows)
    out = {"reconstructable": reconstructable_fraction(H, hcfg), "registrable_share": float(main.mean()),
           "pieces": int(n_pieces), "predicted": reconstructable_fraction(H_main, hcfg),
           "accurate": float((covered * within(err, cfg.tolerance_m)).mean())}
    if dense:
        e = triangulation_error(t_main, camera, cfg.sigma_px, cfg.parallax_cap_deg, rows,
                                axes=direction(yaw[main], pitch[main]), rules=cfg.dense_rules, min_agree=cfg.min_agree)
        out["accurate_dense"] = float((covered * within(e, cfg.tolerance_m)).mean())
    return out
