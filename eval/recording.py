"""The whole run in one rerun recording (RUN/run.rrd), saved without a viewer.

Entity paths:
- world/gt/part_NN         textured GT mesh (textures downscaled to `texture_px` for size)
- world/proxy              the proxy the plan used
- world/plan/...           segmentation coloured by normal, primitives, targets, viewpoints (sgpg.viz)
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

log = logging.getLogger(__name__)


def distance_colours(d: np.ndarray, vmax: float = 0.2) -> np.ndarray:
    """(n, 3) uint8 colours from green (0 m) through yellow to red (>= vmax)."""
    t = np.clip(d / vmax, 0.0, 1.0)
    rgb = np.stack([np.clip(2 * t, 0, 1), np.clip(2 - 2 * t, 0, 1), np.zeros_like(t)], axis=1)
    return (rgb * 255).astype(np.uint8)


def write_recording(run: Path, path: Path | None = None, texture_px: int = 1024, max_dense: int = 400_000,
                    metrics: dict | None = None, gt_points: np.ndarray | None = None) -> Path:
    import rerun as rr
    import trimesh
    from scipy.spatial import cKDTree

    run = Path(run)
    path = Path(path) if path else run / "run.rrd"
    scene = run / "scene"
    meta = json.loads((scene / "scene.json").read_text())
    rr.init("sgpg_run", spawn=False)
    rr.save(str(path))
    rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for part in meta["gt"]["parts"]:
        m = trimesh.load(scene / part, process=False)
        tex = cv2.imread(str((scene / part).with_suffix(".png")), cv2.IMREAD_COLOR)[:, :, ::-1]
        tex = cv2.resize(tex, (texture_px, texture_px), interpolation=cv2.INTER_AREA)
        uv = np.asarray(m.visual.uv) * [1, -1] + [0, 1]        # rerun samples textures from the top-left
        rr.log(f"world/gt/{Path(part).stem}", rr.Mesh3D(vertex_positions=m.vertices, triangle_indices=m.faces,
                                                        vertex_texcoords=uv, albedo_texture=tex), static=True)
    plan_path = run / "plan.json"
    plan = json.loads(plan_path.read_text()) if plan_path.is_file() else None
    if plan:
        proxy = trimesh.load(scene / meta["proxies"][plan["proxy"]]["mesh"], force="mesh")
        rr.log("world/proxy", rr.Mesh3D(vertex_positions=proxy.vertices, triangle_indices=proxy.faces,
                                        albedo_factor=[160, 160, 200, 90]), static=True)
        _log_plan(rr, run, plan)
    flight = run / "flight"
    if (flight / "telemetry.csv").is_file():
        tel = np.genfromtxt(flight / "telemetry.csv", delimiter=",", names=True, usecols=(0, 1, 2, 3))
        traj = np.c_[tel["x"], tel["y"], tel["z"]]
        rr.log("world/flight/trajectory", rr.LineStrips3D([traj], colors=[255, 120, 0], radii=0.05), static=True)
    if (flight / "captures.json").is_file() and plan:
        _log_captures(rr, flight, plan)
    tree = cKDTree(gt_points) if gt_points is not None and len(gt_points) else None
    sparse = run / "recon" / "sparse"
    if (sparse / "points3D.bin").is_file():
        import pycolmap

        rec = pycolmap.Reconstruction(sparse)
        xyz = np.array([p.xyz for p in rec.points3D.values()]).reshape(-1, 3)
        cols = distance_colours(tree.query(xyz)[0]) if tree is not None else \
            np.array([p.color for p in rec.points3D.values()]).reshape(-1, 3)
        rr.log("world/recon/sparse", rr.Points3D(xyz, colors=cols, radii=0.03), static=True)
    dense = run / "recon" / "dense.ply"
    if dense.is_file():
        import open3d as o3d

        pts = np.asarray(o3d.io.read_point_cloud(str(dense)).points)
        if len(pts) > max_dense:
            pts = pts[np.random.default_rng(0).choice(len(pts), max_dense, replace=False)]
        cols = distance_colours(tree.query(pts)[0]) if tree is not None else [200, 200, 200]
        rr.log("world/recon/dense", rr.Points3D(pts, colors=cols, radii=0.01), static=True)
    if metrics:
        for kind in ("precision", "recall", "fscore"):
            for d, v in (metrics.get(kind) or {}).items():
                rr.log(f"metrics/{kind}/{d}", rr.Scalars(float(v)), static=True)
        for key in ("precision_90_m", "recall_90_m"):
            if metrics.get(key) is not None:
                rr.log(f"metrics/{key}", rr.Scalars(float(metrics[key])), static=True)
        rr.log("report", rr.TextDocument("```json\n" + json.dumps(metrics, indent=1) + "\n```",
                                         media_type=rr.MediaType.MARKDOWN), static=True)
    rr.disconnect()
    log.info("recording written to %s", path)
    return path


def _log_plan(rr, run: Path, plan: dict) -> None:
    from sgpg.camera import Camera
    from sgpg.geometry_stage import GeometryConfig, load_scene_proxy, run_geometry
    from sgpg.viz import log_geometry

    try:
        mesh, gz = load_scene_proxy(run / "scene", plan["proxy"])
        cam = Camera.from_dict(plan["camera"])
        geo = run_geometry(mesh, cam, GeometryConfig(plan["gsd_m"], plan["overlap"]["forward"],
                                                     plan["overlap"]["side"]), gz)
        log_geometry(rr, geo, prefix="world/plan")
    except Exception as exc:        # the recording is a picture: a plan it cannot redo is drawn without primitives
        log.warning("primitives not logged: %s", exc)
    from sgpg.export.waypoints import flight_sequence

    pts = flight_sequence(plan["home"], plan["viewpoints"], plan["route"], plan["legs"])["points"]
    rr.log("world/plan/route", rr.LineStrips3D([pts], colors=[30, 30, 30], radii=0.06), static=True)


def _log_captures(rr, flight: Path, plan: dict) -> None:
    caps = json.loads((flight / "captures.json").read_text())
    cam = plan["camera"]
    for k, c in enumerate(caps):
        rr.set_time("capture", sequence=k)
        P = np.asarray(c["cam_from_world"], float)
        R, t = P[:, :3], P[:, 3]
        rr.log("world/camera", rr.Transform3D(translation=-R.T @ t, mat3x3=R.T))
        rr.log("world/camera/image", rr.Pinhole(focal_length=[cam["fx"], cam["fy"]],
                                                principal_point=[cam["cx"], cam["cy"]],
                                                width=cam["width"], height=cam["height"], camera_xyz=rr.ViewCoordinates.RDF,
                                                image_plane_distance=2.0))
        img = cv2.imread(str(flight / c["image"]), cv2.IMREAD_COLOR)
        if img is not None:
            rr.log("world/camera/image", rr.Image(img[:, :, ::-1]).compress(jpeg_quality=75))
