"""The whole run in one rerun recording (RUN/run.rrd), saved without a viewer. It only reads: the
scene, the plan's saved geometry and flight polyline (RUN/planning/), the telemetry and captures,
and the distances evaluation computed.

Entity paths:
- world/gt/part_NN         textured GT mesh (textures downscaled to `texture_px` for size)
- world/proxy              the proxy the plan used
- world/plan/...           segmentation coloured by normal, primitives, targets, viewpoints (sgpg.plan.viz)
- world/plan/route         the planned flight path (home, detour legs, viewpoints)
- world/flight/trajectory  the flown trajectory from the telemetry
- world/camera             on the `capture` timeline: the camera at each shutter (Transform3D +
                           Pinhole) with its photograph (JPEG)
- world/recon/sparse       SfM points, coloured by distance to the GT (green 0 .. red >= 0.2 m)
- world/recon/dense        the fused dense cloud (subsampled), coloured the same way
- metrics/...              precision, recall, F-score per threshold and the 90% distances as scalars
- report                   the metrics as a Markdown document
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import cv2
import numpy as np

from eval.scoring.evaluate import Distances
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import MetricsRecord, PlanRecord, SceneRecord, read_captures
from sgpg.plan.geometry_arrays import PlanPicture
from sgpg.route.flightpath import FlightPath

log = logging.getLogger(__name__)


def distance_colours(d: np.ndarray, vmax: float = 0.2) -> np.ndarray:
    """(n, 3) uint8 colours from green (0 m) through yellow to red (>= vmax)."""
    t = np.clip(d / vmax, 0.0, 1.0)
    rgb = np.stack([np.clip(2 * t, 0, 1), np.clip(2 - 2 * t, 0, 1), np.zeros_like(t)], axis=1)
    return (rgb * 255).astype(np.uint8)


def _log_scene(rec, rr, paths: RunPaths, scene: SceneRecord, texture_px: int) -> None:
    import trimesh

    for part in scene.part_paths(paths.scene):
        m = trimesh.load(part, process=False)
        tex = cv2.imread(str(part.with_suffix(".png")), cv2.IMREAD_COLOR)
        kw = {}
        if tex is not None and getattr(m.visual, "uv", None) is not None:
            tex = cv2.resize(tex[:, :, ::-1], (texture_px, texture_px), interpolation=cv2.INTER_AREA)
            kw = {"vertex_texcoords": np.asarray(m.visual.uv) * [1, -1] + [0, 1], "albedo_texture": tex}
        rec.log(f"world/gt/{part.stem}", rr.Mesh3D(vertex_positions=m.vertices, triangle_indices=m.faces, **kw),
                static=True)


def _log_plan(rec, rr, paths: RunPaths, plan: PlanRecord, scene: SceneRecord) -> None:
    import trimesh

    from sgpg.plan.viz import log_picture

    proxy = trimesh.load(scene.proxy_path(paths.scene, plan.proxy), force="mesh")
    rec.log("world/proxy", rr.Mesh3D(vertex_positions=proxy.vertices, triangle_indices=proxy.faces,
                                     albedo_factor=[160, 160, 200, 90]), static=True)
    if paths.plan_geometry.is_file():
        log_picture(rec, PlanPicture.load(paths.plan_geometry), "world/plan")
    path = FlightPath.load(paths.flight_polyline) if paths.flight_polyline.is_file() else FlightPath.from_plan(plan)
    rec.log("world/plan/route", rr.LineStrips3D([path.points], colors=[30, 30, 30], radii=0.06), static=True)


def _log_flight(rec, rr, paths: RunPaths, plan: PlanRecord) -> None:
    if paths.telemetry_csv.is_file():
        tel = np.genfromtxt(paths.telemetry_csv, delimiter=",", names=True, usecols=(0, 1, 2, 3))
        traj = np.c_[tel["x"], tel["y"], tel["z"]].reshape(-1, 3)
        rec.log("world/flight/trajectory", rr.LineStrips3D([traj], colors=[255, 120, 0], radii=0.05), static=True)
    if not paths.captures_json.is_file():
        return
    cam = plan.camera
    for k, c in enumerate(read_captures(paths.captures_json)):
        rec.set_time("capture", sequence=k)
        R, t = c.cam_from_world[:, :3], c.cam_from_world[:, 3]
        rec.log("world/camera", rr.Transform3D(translation=-R.T @ t, mat3x3=R.T))
        rec.log("world/camera/image", rr.Pinhole(focal_length=[cam["fx"], cam["fy"]], principal_point=[cam["cx"], cam["cy"]],
                                                 width=cam["width"], height=cam["height"], camera_xyz=rr.ViewCoordinates.RDF,
                                                 image_plane_distance=2.0))
        img = cv2.imread(str(c.path(paths.flight)), cv2.IMREAD_COLOR)
        if img is not None:
            rec.log("world/camera/image", rr.Image(img[:, :, ::-1]).compress(jpeg_quality=75))


def _log_metrics(rec, rr, metrics: MetricsRecord) -> None:
    for kind in ("precision", "recall", "fscore"):
        for d, v in getattr(metrics, kind).items():
            rec.log(f"metrics/{kind}/{d}", rr.Scalars(float(v)), static=True)
    for key in ("precision_90_m", "recall_90_m"):
        if getattr(metrics, key) is not None:
            rec.log(f"metrics/{key}", rr.Scalars(float(getattr(metrics, key))), static=True)
    rec.log("report", rr.TextDocument("```json\n" + json.dumps(metrics.to_dict(), indent=1, default=str) + "\n```",
                                      media_type=rr.MediaType.MARKDOWN), static=True)


def write_recording(paths: RunPaths, out: Path, metrics: MetricsRecord, dist: Distances, texture_px: int = 1024) -> Path:
    import rerun as rr

    rec = rr.RecordingStream("sgpg_run")
    rec.save(str(out))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    scene = SceneRecord.from_folder(paths.scene)
    plan = PlanRecord.from_json(paths.plan_json)
    _log_scene(rec, rr, paths, scene, texture_px)
    _log_plan(rec, rr, paths, plan, scene)
    _log_flight(rec, rr, paths, plan)
    if len(dist.sparse_points):
        rec.log("world/recon/sparse", rr.Points3D(dist.sparse_points, colors=distance_colours(dist.sparse_to_gt),
                                                  radii=0.03), static=True)
    if len(dist.dense_points):
        rec.log("world/recon/dense", rr.Points3D(dist.dense_points, colors=distance_colours(dist.dense_to_gt),
                                                 radii=0.01), static=True)
    _log_metrics(rec, rr, metrics)
    rec.flush()
    rec.disconnect()
    log.info("recording written to %s", out)
    return Path(out)
