"""Reconstruction stage: RUN/recon/ (sparse/ COLMAP model, dense.ply, summary.json, colmap.log,
database.db). A failed aerial triangulation is a result (its status), not an error."""

from __future__ import annotations

import time
from pathlib import Path

from eval.pipeline.stage import Stage
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import PlanRecord, read_captures
from sgpg.contract.status import Outcome
from sgpg.contract.summaries import ReconSummary
from sgpg.errors import InputError
from sgpg.geometry.camera import Camera


def inputs(paths: RunPaths, cfg) -> list[Path]:
    """The plan, the photographs and their poses: not the flight's summary or telemetry, so that a flight
    flown again to the same images (its wall-clock figures differ) does not make the model stale."""
    return [paths.plan_json, paths.captures_json, paths.images, *([paths.gcp_json] if paths.gcp_json.is_file() else [])]


def load_flight(src: RunPaths):
    """The plan's camera, the flight's captures (every image checked to exist) and the plan's target per
    viewpoint id."""
    plan = PlanRecord.from_json(src.plan_json)
    caps = read_captures(src.captures_json)
    for c in caps:
        image = c.path(src.flight)
        if not image.is_file():
            raise InputError(f"{src.captures_json} lists {c.image}, which does not exist (fly again: sgpg fly --run "
                             f"{src.root} --overwrite)")
        if not _decodes(image):
            raise InputError(f"{image} is damaged: it does not decode as an image (fly again: sgpg fly --run "
                             f"{src.root} --overwrite)")
    return Camera.from_dict(plan.camera), caps, {v.id: v.target for v in plan.viewpoints}


def _decodes(path: Path) -> bool:
    import cv2

    return cv2.imread(str(path), cv2.IMREAD_UNCHANGED) is not None


def _true_lens(src: RunPaths) -> dict | None:
    """The lens the photographs were taken with (flight/summary.json), None when they are the plan's pinhole."""
    from sgpg.contract.summaries import FlightSummary

    return FlightSummary.read(src.flight_summary).lens if src.flight_summary.is_file() else None


def run(src: RunPaths, out: RunPaths, cfg, progress) -> None:
    from eval.reconstruction.calibration import calibration_error, camera_of, undistorter
    from eval.reconstruction.dense import run_dense
    from eval.reconstruction.sfm import run_sfm

    camera, caps, targets = load_flight(src)
    rc = cfg.reconstruct
    t0 = time.perf_counter()
    gcps = None
    if rc.sfm.use_gcp and src.gcp_json.is_file():
        from eval.reconstruction.gcp import read_gcps

        gcps = read_gcps(src.gcp_json)
    lens = _true_lens(src)
    sfm = run_sfm(caps, src.images, camera, out.recon, rc.sfm, progress=progress, targets=targets, gcps=gcps, lens=lens)
    summary = ReconSummary(status=sfm.status, sfm=sfm.to_dict())
    if Outcome.of(sfm.status) is Outcome.OK:
        est = sfm.camera
        summary.sfm["calibration"] = calibration_error(est, lens)
        dense = run_dense(sfm.reconstruction, src.images, camera_of(est).K, out.dense_ply, rc.dense, progress=progress,
                          sparse_dir=out.sparse, gsd_m=sfm.mean_gsd_m, undistort=undistorter(est))
        summary.dense = dense.__dict__ | {"path": out.recon_files.rel(out.dense_ply) if dense.path else None}
        if Outcome.of(dense.status) is not Outcome.OK:
            summary.status = dense.status
    summary.seconds = time.perf_counter() - t0
    summary.write(out.recon_summary)


STAGE = Stage("reconstruct", "reconstruct", lambda cfg: ("recon",), inputs, run)
