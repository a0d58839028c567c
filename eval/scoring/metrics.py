"""Model quality against the ground truth, the paper's protocol (section 4.1) with exact distances.

- GT: the GT mesh over the surfaces that exist to be seen (the GT of built-in scenes already leaves out
  ground under buildings and bottom faces; for imported meshes the planner's visibility filter, faces
  facing down at the ground and faces enclosed in solids, is applied), sampled uniformly at `gt_density`
  points/m^2 (400) for recall, every face and sample classed ground, wall, roof or other
  (eval.scoring.truth);
- precision(d): the share of the reconstruction within d of the GT surface, each point's distance the
  exact point-to-mesh distance (not to the nearest GT sample, which at 5 cm spacing read 20.6% at 2 cm
  where the surface gives 73%); every 5 cm voxel of the reconstruction (half the headline threshold, as
  Tanks and Temples samples at its threshold) weighs as one, so a dense patch does not outvote a sparse
  one, but the points keep their own positions (voxel centroids carry up to 4.3 cm of quantisation);
- recall(d): the share of GT samples within d of the nearest reconstructed point (all of them); dense
  enough that doubling the density moves every figure by less than 0.2 pt (a test);
- F = 2PR / (P + R) at 0.02, 0.05, 0.1, 0.2 and 0.5 m, the 90% distances both ways (precision's voxel
  weighted), the same per class (`by_class`) and without the ground (`without_ground`: the GT less its
  ground class, the reconstruction less the points nearest to it), since flat ground is 59-64% of the
  built-in scenes' GT and dilutes what plans differ in;
- an optional crop to a region of interest (axis-aligned box) applied to both;
- recall distances are exact up to 1 m; beyond that (only the 90% distances need them) they are taken to
  a 0.25 m voxel version of the cloud, within its voxel diagonal (0.43 m) of the exact value: an unbounded
  kd-tree query from a point metres away from a dense surface visits a large part of the tree.
Also the reconstructable fraction from H on the GT mesh for the flown camera poses.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from eval.reconstruction.voxels import voxel_index, voxel_means
from eval.scoring.truth import CLASSES, GROUND, GroundTruth, ground_truth
from sgpg.options import opt

log = logging.getLogger(__name__)

THRESHOLDS = (0.02, 0.05, 0.1, 0.2, 0.5)
FIGURE_CAP_M = 0.5               # distances in the pictures are shown up to this


@dataclass(frozen=True)
class MetricsConfig:
    gt_density: float = opt(400.0, "GT samples per m^2 of visible GT surface")
    headline_m: float = opt(0.1, "the headline threshold, m (its 90% distances are reported)")
    max_gt_points: int = opt(12_000_000, "most GT samples")
    roi: tuple[tuple[float, float, float], tuple[float, float, float]] | None = opt(
        None, "region of interest (min corner, max corner) applied to both clouds, world ENU")
    seed: int = opt(0, "seed of the GT sampling")
    workers: int = opt(2, "threads of the nearest-neighbour queries")


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point per occupied voxel: the centroid of the points in it."""
    return voxel_means(points, voxel)[0]


def nearest_distances(cloud: np.ndarray, query: np.ndarray, workers: int = 2, tree: cKDTree | None = None,
                      exact_m: float = 1.0, coarse_voxel_m: float = 0.25) -> np.ndarray:
    """(n,) distance of each query point to the cloud: exact up to exact_m, approximate beyond (see
    the module text)."""
    tree = tree or cKDTree(cloud)
    d = tree.query(query, workers=workers, distance_upper_bound=exact_m)[0]
    far = ~np.isfinite(d)
    if far.any():
        coarse = cKDTree(voxel_downsample(cloud, coarse_voxel_m))
        d[far] = np.maximum(coarse.query(query[far], workers=workers)[0], exact_m)
    return d


def in_roi(points: np.ndarray, roi) -> np.ndarray:
    """(n,) bool: the points inside the region of interest (all of them without one)."""
    if roi is None:
        return np.ones(len(points), bool)
    lo, hi = np.asarray(roi[0]), np.asarray(roi[1])
    return ((points >= lo) & (points <= hi)).all(axis=1)


def _weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values)
    c = np.cumsum(weights[order])
    return float(values[order][min(int(np.searchsorted(c, q * c[-1])), len(c) - 1)])


def _curves(d_rec: np.ndarray, w: np.ndarray, d_gt: np.ndarray) -> dict:
    """Precision, recall, F at every threshold and the 90% distances of one class (or all)."""
    out = {"precision": {}, "recall": {}, "fscore": {}, "precision_90_m": None, "recall_90_m": None,
           "n_recon_points": int(len(d_rec)), "n_gt_points": int(len(d_gt))}
    for d in THRESHOLDS:
        p = float(w[d_rec < d].sum() / w.sum()) if len(d_rec) else 0.0
        r = float((d_gt < d).mean()) if len(d_gt) else 0.0
        out["precision"][str(d)], out["recall"][str(d)] = p, r
        out["fscore"][str(d)] = 2 * p * r / (p + r) if p + r > 0 else 0.0
    if len(d_rec):
        out["precision_90_m"] = _weighted_quantile(d_rec, w, 0.9)
    if len(d_gt):
        out["recall_90_m"] = float(np.percentile(d_gt, 90))
    return out


def compare(recon: np.ndarray, gt: GroundTruth, cfg: MetricsConfig = MetricsConfig()) -> dict:
    """Precision/recall/F-score and 90% distances of a reconstructed cloud against the ground truth, for the
    whole scene, per class (`by_class`) and without the ground (`without_ground`)."""
    samples, s_cls = gt.samples, gt.sample_class
    if cfg.roi is not None:
        keep = in_roi(samples, cfg.roi)
        samples, s_cls = samples[keep], s_cls[keep]
        recon = recon[in_roi(recon, cfg.roi)] if len(recon) else recon
    if len(recon) == 0 or len(samples) == 0:
        empty = _curves(np.zeros(0), np.zeros(0), np.zeros(0))
        out = empty | {"n_gt_points": int(len(samples)), "n_recon_points": int(len(recon)),
                       "by_class": {c: _curves(np.zeros(0), np.zeros(0), np.zeros(0)) for c in CLASSES},
                       "without_ground": empty}
        out["status"] = "empty reconstruction" if len(recon) == 0 else "empty ground truth"
        return out
    d_rec, r_cls = gt.closest(recon)
    inv = voxel_index(recon, cfg.headline_m / 2)
    w = 1.0 / np.bincount(inv)[inv]
    d_gt = nearest_distances(recon, samples, cfg.workers)
    out = _curves(d_rec, w, d_gt)
    out["n_recon_voxels"] = int(inv.max() + 1)
    out["by_class"] = {c: _curves(d_rec[r_cls == k], w[r_cls == k], d_gt[s_cls == k]) for k, c in enumerate(CLASSES)}
    out["without_ground"] = _curves(d_rec[r_cls != GROUND], w[r_cls != GROUND], d_gt[s_cls != GROUND])
    out["status"] = "ok"
    return out


def evaluated_gt_mesh(scene_dir, scene) -> trimesh.Trimesh:
    """The GT mesh of a scene (a SceneRecord) restricted to surfaces that exist to be seen."""
    from sgpg.primitives.segment import visible_faces
    from sgpg.site.proxy import read_mesh

    mesh = read_mesh(scene.gt_path(scene_dir))          # geometry only: loading the textures costs gigabytes
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    mesh.merge_vertices()
    meta = scene.raw
    if meta.get("has_imported_gt") or meta.get("import_offset_m", [0, 0, 0]) != [0.0, 0.0, 0.0]:
        keep = visible_faces(mesh, scene.ground_z, 0.2)
        mesh.update_faces(keep)
        mesh.remove_unreferenced_vertices()
    if scene.area is not None:                 # a cut site: the obstacles around it are not scored
        from sgpg.site.area import in_targets

        mesh.update_faces(in_targets(mesh.triangles_center, scene.area.targets, SITE_PAD_M))
        mesh.remove_unreferenced_vertices()
    return mesh


SITE_PAD_M = 0.5               # the scored region: the scene's bounds grown by this


def on_site(points: np.ndarray, scene) -> np.ndarray:
    """(n,) bool: reconstructed points over the site (the scene's xy bounds, padded): what is scored. The flight's
    world continues beyond the site (sim.surroundings); what is reconstructed there is not the site's model."""
    b = scene.raw.get("bounds") or {}
    if not b or not len(points):
        return np.ones(len(points), bool)
    lo, hi = np.asarray(b["min"][:2], float) - SITE_PAD_M, np.asarray(b["max"][:2], float) + SITE_PAD_M
    return ((points[:, :2] >= lo) & (points[:, :2] <= hi)).all(axis=1)


def scene_ground_truth(scene_dir, cfg: MetricsConfig = MetricsConfig()) -> GroundTruth:
    """The ground truth of a scene folder as the evaluate stage scores against it."""
    from sgpg.contract.records import SceneRecord

    scene = SceneRecord.from_folder(scene_dir)
    return ground_truth(evaluated_gt_mesh(scene_dir, scene), cfg.gt_density, cfg.max_gt_points, cfg.seed,
                        scene.ground_z, scene.raw.get("objects"))


def flown_reconstructable_fraction(mesh: trimesh.Trimesh, captures: list, camera, gsd_m: float,
                                   per_m2: float = 1.0, seed: int = 0, heuristic=None) -> float:
    """Share of uniform GT samples with H >= HT for the flown camera poses (occlusion by the GT), judged by
    the heuristic settings the plan was made with (`heuristic`, a HeuristicConfig; its defaults if None)."""
    from sgpg.geometry.raycast import Raycaster
    from sgpg.reconstructability.heuristic import (
        HeuristicConfig,
        h_values,
        reach_m,
        reconstructable_fraction,
        visibility,
    )

    if not captures:
        return 0.0
    n = int(min(40_000, max(100, mesh.area * per_m2)))
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    nor = mesh.face_normals[face]
    P = np.array([c.cam_from_world for c in captures], float)
    R = P[:, :, :3]
    C = np.einsum("nji,nj->ni", R, -P[:, :, 3])
    cfg = heuristic or HeuristicConfig()
    dmax = reach_m(camera, gsd_m, cfg)
    table = visibility(np.asarray(pts), nor, C, R, camera, dmax, cfg, Raycaster(mesh))
    return reconstructable_fraction(h_values(table, dmax, cfg), cfg)
