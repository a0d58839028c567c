"""A run folder made without running the pipeline: every file a finished run has, and a ledger whose hashes
match them, so that the regression gate's checks (eval.experiments.verify) can be tested in a second, and
each test can then break one thing."""

import json
import os
from pathlib import Path

import cv2
import numpy as np

from eval.config import RunConfig
from eval.pipeline.ledger import Ledger, inputs_hash
from eval.pipeline.runner import registry
from sgpg.contract.files import dumps
from sgpg.contract.paths import RunPaths


def forged_run(root: Path, metrics: dict, plan_record, scene_dir: Path) -> RunPaths:
    """A finished-looking run at root with these metrics (their `plan` figures become plan.json's)."""
    from dataclasses import replace

    paths = RunPaths(root)
    paths.root.mkdir(parents=True)
    os.symlink(scene_dir, paths.scene)
    plan_metrics = {**plan_record.metrics, **metrics.get("plan", {})}
    replace(plan_record, metrics=plan_metrics).write(paths.plan_json)
    metrics = {**metrics, "plan": plan_metrics}
    for folder in (paths.mission, paths.planning, paths.evaluation, paths.images, paths.recon):
        folder.mkdir(parents=True, exist_ok=True)
    for f in (paths.plan_png, paths.report_md, paths.report_png, paths.mission / "index.json",
              paths.planning / "geometry.npz", paths.evaluation / "distances.npz"):
        f.write_text("forged")
    caps = []
    for k in range(int(metrics.get("n_images") or 0)):
        name = f"images/{k:04d}.png"
        cv2.imwrite(str(paths.flight / name), np.full((8, 8, 3), k % 255, np.uint8))
        p = [float(k), 0.0, 20.0]
        caps.append({"image": name, "viewpoint_id": 0, "position_commanded": p, "position_actual": p,
                     "position_reported": p, "cam_from_world": np.eye(3, 4).tolist(), "yaw_deg": 0.0,
                     "pitch_deg": -90.0, "t_s": float(k), "energy_j": 0.0})
    paths.captures_json.write_text(json.dumps(caps))
    paths.recon_summary.write_text(json.dumps({"status": "ok", "sfm": {"n_images": len(caps), "n_registered": 0}}))
    paths.metrics_json.write_text(dumps(metrics))
    cfg, ledger = RunConfig(), Ledger(paths.stages_json)
    for stage in registry():
        outputs = {a: getattr(paths, a) for a in stage.outputs(cfg)}
        ledger.complete(stage.name, "forged", inputs_hash(stage.inputs(paths, cfg)), outputs, 0.0, {})
    return paths
