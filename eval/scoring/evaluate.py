"""Evaluation: the model against the ground truth -> a `MetricsRecord` and the distances that the
report and the recording draw (`Distances`, saved as RUN/evaluation/distances.npz), so that neither
of them loads the GT or the dense cloud again."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from eval.reconstruction.sfm import FAILED
from eval.scoring.metrics import (
    FIGURE_CAP_M,
    compare,
    flown_reconstructable_fraction,
    on_site,
    scene_ground_truth,
)
from eval.scoring.truth import GroundTruth
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import (
    MetricsRecord,
    PlanRecord,
    SceneRecord,
    read_captures,
)
from sgpg.contract.status import Outcome
from sgpg.contract.summaries import ReconSummary
from sgpg.errors import InputError
from sgpg.geometry.camera import Camera
from sgpg.reconstructability.heuristic import HeuristicConfig

log = logging.getLogger(__name__)

FIGURE_GT_POINTS = 150_000      # GT samples in the report's coverage picture
RECORDING_DENSE_POINTS = 400_000


@dataclass(frozen=True)
class Distances:
    gt_points: np.ndarray        # (n, 3) a subsample of the GT samples
    gt_to_recon: np.ndarray      # (n,) their distance to the dense cloud, capped at FIGURE_CAP_M (inf: none near)
    dense_points: np.ndarray     # (m, 3) a subsample of the dense cloud
    dense_to_gt: np.ndarray      # (m,) their distance to the GT surface
    sparse_points: np.ndarray    # (k, 3) the SfM points
    sparse_to_gt: np.ndarray     # (k,)

    def save(self, path: Path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in fields(self)})

    @staticmethod
    def load(path: Path) -> "Distances":
        with np.load(path) as z:
            return Distances(**{f.name: z[f.name] for f in fields(Distances)})


def recorded_heuristic(plan: PlanRecord) -> HeuristicConfig:
    """The heuristic settings plan.json records (config.heuristic), for judging the flight as it was planned;
    the defaults for a plan that records none. Keys this version does not know are refused in one line."""
    given = (plan.config or {}).get("heuristic")
    if not given:
        return HeuristicConfig()
    unknown = set(given) - {f.name for f in fields(HeuristicConfig)}
    if unknown:
        raise InputError(f"plan.json config.heuristic has keys this version does not know: {', '.join(sorted(unknown))}")
    return HeuristicConfig(**given)


def _subsample(points: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    if len(points) <= n:
        return points
    return points[np.sort(np.random.default_rng(seed).choice(len(points), n, replace=False))]


def _sparse_points(paths: RunPaths) -> np.ndarray:
    if not (paths.sparse / "points3D.bin").is_file():
        return np.zeros((0, 3))
    import pycolmap

    rec = pycolmap.Reconstruction(paths.sparse)
    return np.array([p.xyz for p in rec.points3D.values()]).reshape(-1, 3)


def _distances(paths: RunPaths, gt: GroundTruth, dense: np.ndarray, workers: int) -> Distances:
    gsub = _subsample(gt.samples, FIGURE_GT_POINTS)
    if len(dense):
        g2r = cKDTree(dense).query(gsub, distance_upper_bound=FIGURE_CAP_M + 0.01, workers=workers)[0]
    else:
        g2r = np.full(len(gsub), np.inf)
    dsub = _subsample(dense, RECORDING_DENSE_POINTS)
    sparse = _sparse_points(paths)
    return Distances(gsub, g2r, dsub, gt.closest(dsub)[0], sparse, gt.closest(sparse)[0])


def evaluate(paths: RunPaths, cfg, progress=None) -> tuple[MetricsRecord, Distances]:
    """Metrics (file contract plus extras) and distances of the run at `paths`; cfg: EvaluateConfig."""
    step = (lambda k, label: progress(k, 5, label)) if progress else (lambda k, label: None)
    plan = PlanRecord.from_json(paths.plan_json)
    caps = read_captures(paths.captures_json)
    summary = ReconSummary.read(paths.recon_summary)
    t0 = time.perf_counter()
    mc = cfg.metrics
    step(0, "GT samples")
    gt = scene_ground_truth(paths.scene, mc)
    mesh = gt.mesh
    step(1, "precision and recall")
    ok = summary.outcome is Outcome.OK and paths.dense_ply.is_file()
    dense = _read_ply(paths.dense_ply) if ok else np.zeros((0, 3))
    site = on_site(dense, SceneRecord.from_folder(paths.scene))
    off_site = int((~site).sum())
    dense = dense[site]
    m = compare(dense, gt, mc)
    status = m["status"] if ok else (summary.status if summary.outcome is not Outcome.OK else Outcome.NO_DENSE_MODEL.value)
    step(2, "distances for the pictures")
    dist = _distances(paths, gt, dense, mc.workers)
    step(3, "flown reconstructable fraction")
    sfm = summary.sfm
    flown = flown_reconstructable_fraction(mesh, caps, Camera.from_dict(plan.camera), plan.gsd_m,
                                           heuristic=recorded_heuristic(plan))
    n_reg = summary.n_registered
    if status == FAILED:
        status = f"{FAILED} ({n_reg} of {len(caps)} images registered)"
    extra = {"reprojection_error_px": sfm.get("reprojection_error_px"), "mean_gsd_m": sfm.get("mean_gsd_m"),
             "alignment_error_m": sfm.get("alignment_error_m"), "calibration": sfm.get("calibration"),
             "ground_control": sfm.get("gcp"), "stereo_gsd_m": (summary.dense or {}).get("stereo_gsd_m"),
             "stereo_scale": (summary.dense or {}).get("scale"),
             "n_dense_points": m["n_recon_points"],
             "n_gt_points": m["n_gt_points"], "reconstructable_fraction_flown": flown, "plan": plan.metrics,
             "by_class": m["by_class"], "without_ground": m["without_ground"], "n_dense_points_off_site": off_site,
             "seconds": {"evaluate_s": time.perf_counter() - t0, "reconstruct_s": summary.seconds}}
    record = MetricsRecord(status=status, precision=m["precision"], recall=m["recall"], fscore=m["fscore"],
                           precision_90_m=m["precision_90_m"], recall_90_m=m["recall_90_m"], n_images=len(caps),
                           n_registered=n_reg, extra=extra)
    step(4, "done")
    return record, dist


def _read_ply(path: Path) -> np.ndarray:
    import open3d as o3d

    return np.asarray(o3d.io.read_point_cloud(str(path)).points)
