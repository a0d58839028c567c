"""Model quality against the ground truth, the paper's protocol (section 4.1).

- GT points: the GT mesh sampled uniformly at `gt_density` points/m^2 (400) over the surfaces that
  exist to be seen: the GT of built-in scenes already leaves out ground under buildings and bottom
  faces; for imported meshes the same visibility filter as the planner's (faces facing down at the
  ground, faces enclosed in solids) is applied;
- reconstruction: downsampled once, on a voxel grid of half the headline threshold (0.05 m for
  0.1 m, as Tanks and Temples does at its threshold), and every threshold is scored on that one
  sample, so precision and recall can only grow with the threshold (downsampling afresh per
  threshold let sparse outliers keep their own voxels while dense surfaces collapsed, and precision
  fell from 0.2 to 0.5 m). The headline F-score is what it was; below the headline the scores carry
  the grid's quantisation (a voxel centroid lies within 4.3 cm of its points);
- nearest-neighbour distances both ways (scipy cKDTree); precision(d) = share of reconstructed
  points within d of the GT, recall(d) = share of GT points within d of the reconstruction,
  F = 2PR / (P + R), at 0.02, 0.05, 0.1, 0.2 and 0.5 m; the 90% distances both ways;
- an optional crop to a region of interest (axis-aligned box) applied to both clouds;
- distances are exact up to 1 m; beyond that (only the 90% distances need them) they are taken to a
  0.25 m voxel version of the other cloud, within its voxel diagonal (0.43 m) of the exact value: an
  unbounded kd-tree query from a point metres away from a dense surface visits a large part of the
  tree (a nadir flight's facades took half an hour on town).
Also the reconstructable fraction from H on the GT mesh for the flown camera poses.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from eval.reconstruction.voxels import voxel_means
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


def sample_gt(mesh: trimesh.Trimesh, density: float, max_points: int, seed: int) -> np.ndarray:
    """(n, 3) uniform samples of a mesh surface at `density` points per m^2 (capped at max_points)."""
    n = int(min(max_points, mesh.area * density))
    if n < int(mesh.area * density):
        log.warning("GT sampling capped at %d points (%.0f pts/m^2 instead of %.0f)", n, n / mesh.area, density)
    pts, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.asarray(pts)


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


def crop(points: np.ndarray, roi) -> np.ndarray:
    if roi is None or len(points) == 0:
        return points
    lo, hi = np.asarray(roi[0]), np.asarray(roi[1])
    return points[((points >= lo) & (points <= hi)).all(axis=1)]


def compare(recon: np.ndarray, gt: np.ndarray, cfg: MetricsConfig = MetricsConfig(), gt_tree: cKDTree | None = None) -> dict:
    """Precision/recall/F-score and 90% distances of a reconstructed cloud against GT points
    (gt_tree: a kd-tree of `gt` already built, used when no region of interest crops it)."""
    if cfg.roi is not None:
        gt_tree = None
    gt = crop(gt, cfg.roi)
    recon = crop(recon, cfg.roi)
    out = {"precision": {}, "recall": {}, "fscore": {}, "precision_90_m": None, "recall_90_m": None,
           "n_recon_points": int(len(recon)), "n_gt_points": int(len(gt))}
    if len(recon) == 0 or len(gt) == 0:
        for d in THRESHOLDS:
            out["precision"][str(d)] = out["recall"][str(d)] = out["fscore"][str(d)] = 0.0
        out["status"] = "empty reconstruction" if len(recon) == 0 else "empty ground truth"
        return out
    gt_tree = gt_tree or cKDTree(gt)
    rec_ds = voxel_downsample(recon, cfg.headline_m / 2)
    d_rec = nearest_distances(gt, rec_ds, cfg.workers, gt_tree)
    d_gt = nearest_distances(rec_ds, gt, cfg.workers, cKDTree(rec_ds))
    out["precision_90_m"] = float(np.percentile(d_rec, 90))
    out["recall_90_m"] = float(np.percentile(d_gt, 90))
    out["n_recon_points_downsampled"] = int(len(rec_ds))
    for d in THRESHOLDS:
        p, r = float((d_rec < d).mean()), float((d_gt < d).mean())
        out["precision"][str(d)] = p
        out["recall"][str(d)] = r
        out["fscore"][str(d)] = 2 * p * r / (p + r) if p + r > 0 else 0.0
    out["status"] = "ok"
    return out


def evaluated_gt_mesh(scene_dir, scene) -> trimesh.Trimesh:
    """The GT mesh of a scene (a SceneRecord) restricted to surfaces that exist to be seen."""
    from sgpg.primitives.segment import visible_faces

    mesh = trimesh.load(scene.gt_path(scene_dir), force="mesh", process=False)
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    mesh.merge_vertices()
    meta = scene.raw
    if meta.get("has_imported_gt") or meta.get("import_offset_m", [0, 0, 0]) != [0.0, 0.0, 0.0]:
        keep = visible_faces(mesh, scene.ground_z, 0.2)
        mesh.update_faces(keep)
        mesh.remove_unreferenced_vertices()
    return mesh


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
