"""The reconstruction and evaluation stages of a run folder (RUN/recon/, RUN/metrics.json, RUN/run.rrd)."""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eval.dense import DenseConfig, run_dense
from eval.metrics import MetricsConfig, compare, evaluated_gt_mesh, flown_reconstructable_fraction, sample_gt
from eval.sfm import FAILED, SfMConfig, load_captures, run_sfm
from sgpg.camera import Camera
from sgpg.errors import InputError
from sgpg.files import dumps, read_json

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReconstructConfig:
    sfm: SfMConfig = field(default_factory=SfMConfig)
    dense: DenseConfig = field(default_factory=DenseConfig)


def _plan(run: Path) -> dict:
    return read_json(Path(run) / "plan.json")


def reconstruct_run(run: Path, cfg: ReconstructConfig = ReconstructConfig(), progress=None) -> dict:
    """SfM + dense for RUN/flight; writes RUN/recon/{sparse/, dense.ply, summary.json, colmap.log}."""
    run = Path(run)
    plan = _plan(run)
    camera = Camera.from_dict(plan["camera"])
    recon = run / "recon"
    t0 = time.perf_counter()
    sfm = run_sfm(run / "flight", camera, recon, cfg.sfm, progress=(lambda i, n, s: progress(i, 6, s)) if progress else None)
    summary = {"sfm": sfm.to_dict(), "status": sfm.status}
    if sfm.status == "ok":
        dense = run_dense(sfm.reconstruction, run / "flight" / "images", camera.K, recon / "dense.ply", cfg.dense,
                          progress=(lambda i, n, s: progress(4 + i / max(n, 1), 6, s)) if progress else None,
                          sparse_dir=recon / "sparse")
        summary["dense"] = dense.__dict__
        if dense.status != "ok":
            summary["status"] = dense.status
    summary["seconds"] = time.perf_counter() - t0
    (recon / "summary.json").write_text(dumps(summary))
    return summary


def evaluate_run(run: Path, cfg: MetricsConfig = MetricsConfig(), recording: bool = True) -> dict:
    """metrics.json (DESIGN.md keys plus extras) and, if asked, the run's rerun recording."""
    run = Path(run)
    plan = _plan(run)
    scene = run / "scene"
    meta = read_json(scene / "scene.json")
    caps = load_captures(run / "flight")
    summary_path = run / "recon" / "summary.json"
    if not summary_path.is_file():
        raise InputError(f"{summary_path} does not exist; run `sgpg reconstruct` first")
    summary = json.loads(summary_path.read_text())
    t0 = time.perf_counter()
    mesh = evaluated_gt_mesh(scene, meta)
    gt = sample_gt(mesh, cfg.gt_density, cfg.max_gt_points, cfg.seed)
    dense = run / "recon" / "dense.ply"
    if summary["status"] == "ok" and dense.is_file():
        import open3d as o3d

        pts = np.asarray(o3d.io.read_point_cloud(str(dense)).points)
        m = compare(pts, gt, cfg)
        status = m["status"]
    else:
        m = compare(np.zeros((0, 3)), gt, cfg)
        status = summary["status"] if summary["status"] != "ok" else "no dense model"
    sfm = summary.get("sfm", {})
    camera = Camera.from_dict(plan["camera"])
    metrics = {
        "status": status,
        "precision": m["precision"], "recall": m["recall"], "fscore": m["fscore"],
        "precision_90_m": m["precision_90_m"], "recall_90_m": m["recall_90_m"],
        "n_images": len(caps), "n_registered": int(sfm.get("n_registered", 0)),
        "reprojection_error_px": sfm.get("reprojection_error_px"), "mean_gsd_m": sfm.get("mean_gsd_m"),
        "alignment_error_m": sfm.get("alignment_error_m"),
        "n_dense_points": m["n_recon_points"], "n_gt_points": m["n_gt_points"],
        "reconstructable_fraction_flown": flown_reconstructable_fraction(mesh, caps, camera, plan["gsd_m"]),
        "plan": plan.get("metrics", {}),
        "seconds": {"evaluate_s": time.perf_counter() - t0, "reconstruct_s": summary.get("seconds")},
    }
    if status == FAILED:
        metrics["status"] = f"{FAILED} ({metrics['n_registered']} of {metrics['n_images']} images registered)"
    (run / "metrics.json").write_text(dumps(metrics))
    if recording:
        from eval.recording import write_recording

        write_recording(run, metrics=metrics, gt_points=gt[:: max(1, len(gt) // 2_000_000)])
    return metrics
