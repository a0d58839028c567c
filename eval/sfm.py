"""Structure from motion with pycolmap on the CPU: RUN/flight -> RUN/recon/sparse.

SIFT features (threads and image size in the config); the capture positions as given to
reconstruction (`position_reported`, with simulated RTK noise) written as pose priors; spatial
matching in 3D (`ignore_z=False`) between images within `max_pair_distance_m`, or exhaustive
matching for small sets; incremental mapping that uses the position priors; then a Sim3 alignment
of the model to the reported positions ("positions imported", as in the paper). The camera is the
plan's pinhole camera, held fixed (a calibrated camera, as for a mapping drone).

When mapping fails or registers fewer than `min_registered_fraction` of the images, the result's
status is "aerial triangulation failed" with the counts; nothing raises.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sgpg.camera import Camera
from sgpg.files import redirect_fd

log = logging.getLogger(__name__)

FAILED = "aerial triangulation failed"


@dataclass(frozen=True)
class SfMConfig:
    num_threads: int = 2
    max_image_size: int = 1280
    max_num_features: int = 4096
    exhaustive_below: int = 30           # images; fewer are matched exhaustively
    max_pair_distance_m: float = 40.0
    max_neighbours: int = 15
    min_registered_fraction: float = 0.5
    prior_sigma_m: tuple[float, float, float] = (0.02, 0.02, 0.03)
    seed: int = 0


@dataclass
class SfMResult:
    status: str
    n_images: int
    n_registered: int = 0
    n_points: int = 0
    reprojection_error_px: float | None = None
    mean_gsd_m: float | None = None
    alignment_error_m: float | None = None       # mean distance of aligned centres to the reported positions
    seconds: dict = field(default_factory=dict)
    reconstruction: object = None                # pycolmap.Reconstruction when ok

    def to_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "reconstruction"}


def colmap_log(path: Path):
    """COLMAP's own log (glog on stderr) goes to `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return redirect_fd(2, path)


def load_captures(flight_dir: Path) -> list[dict]:
    path = Path(flight_dir) / "captures.json"
    if not path.is_file():
        from sgpg.errors import InputError

        raise InputError(f"{path} does not exist; run `sgpg fly` first")
    return json.loads(path.read_text())


def run_sfm(flight_dir: Path, camera: Camera, out_dir: Path, config: SfMConfig = SfMConfig(),
            progress=None) -> SfMResult:
    """Reconstruct the captures of `flight_dir`; writes out_dir/{database.db, sparse/, colmap.log}."""
    import pycolmap

    caps = load_captures(flight_dir)
    names = [c["image"].split("/", 1)[1] if c["image"].startswith("images/") else c["image"] for c in caps]
    image_dir = Path(flight_dir) / "images"
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    db_path = out_dir / "database.db"
    if db_path.exists():
        db_path.unlink()
    sparse = out_dir / "sparse"
    if sparse.exists():
        shutil.rmtree(sparse)
    sparse.mkdir()
    res = SfMResult(FAILED, len(caps))
    if len(caps) < 3:
        log.warning("only %d images: nothing to triangulate", len(caps))
        return res
    logfile = out_dir / "colmap.log"
    t = {}

    def step(i, name):
        if progress:
            progress(i, 4, name)

    t0 = time.perf_counter()
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = "PINHOLE"
    reader.camera_params = f"{camera.fx},{camera.fy},{camera.cx},{camera.cy}"
    ext = pycolmap.FeatureExtractionOptions()
    ext.num_threads = config.num_threads
    ext.max_image_size = config.max_image_size
    ext.sift.max_num_features = config.max_num_features
    ext.use_gpu = False
    step(0, "features")
    with colmap_log(logfile):
        pycolmap.extract_features(db_path, image_dir, image_names=names, camera_mode=pycolmap.CameraMode.SINGLE,
                                  reader_options=reader, extraction_options=ext, device=pycolmap.Device.cpu)
    t["features_s"] = time.perf_counter() - t0
    # pose priors from the reported (noisy) capture positions
    by_name = {n: c for n, c in zip(names, caps)}
    cov = np.diag(np.square(config.prior_sigma_m))
    db = pycolmap.Database.open(db_path)
    try:
        for image in db.read_all_images():
            c = by_name[image.name]
            prior = pycolmap.PosePrior()
            prior.position = np.asarray(c["position_reported"], float)
            prior.position_covariance = cov
            prior.coordinate_system = pycolmap.PosePriorCoordinateSystem.CARTESIAN
            prior.corr_data_id = image.data_id
            db.write_pose_prior(prior)
    finally:
        db.close()
    t0 = time.perf_counter()
    step(1, "matching")
    mopt = pycolmap.FeatureMatchingOptions()
    mopt.num_threads = config.num_threads
    mopt.use_gpu = False
    with colmap_log(logfile):
        if len(caps) < config.exhaustive_below:
            pycolmap.match_exhaustive(db_path, matching_options=mopt, device=pycolmap.Device.cpu)
        else:
            pair = pycolmap.SpatialPairingOptions()
            pair.ignore_z = False
            pair.max_distance = config.max_pair_distance_m
            pair.max_num_neighbors = config.max_neighbours
            pycolmap.match_spatial(db_path, matching_options=mopt, pairing_options=pair, device=pycolmap.Device.cpu)
    t["matching_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    step(2, "mapping")
    popt = pycolmap.IncrementalPipelineOptions()
    popt.num_threads = config.num_threads
    popt.use_prior_position = True
    popt.ba_refine_focal_length = False
    popt.ba_refine_principal_point = False
    popt.ba_refine_extra_params = False
    popt.random_seed = config.seed
    popt.multiple_models = False
    try:
        with colmap_log(logfile):
            models = pycolmap.incremental_mapping(db_path, image_dir, sparse, popt)
    except Exception as exc:          # pycolmap raises on degenerate input; a failed AT is a result
        log.warning("mapping failed: %s", exc)
        models = {}
    t["mapping_s"] = time.perf_counter() - t0
    res.seconds = t
    if not models:
        log.warning("%s: no model", FAILED)
        return res
    rec = max(models.values(), key=lambda r: r.num_reg_images())
    res.n_registered = int(rec.num_reg_images())
    res.n_points = int(rec.num_points3D())
    if res.n_registered < max(3, config.min_registered_fraction * len(caps)):
        log.warning("%s: %d of %d images registered", FAILED, res.n_registered, len(caps))
        return res
    step(3, "alignment")
    reg = [im for im in rec.images.values() if im.has_pose]
    locs = np.array([by_name[im.name]["position_reported"] for im in reg])
    ransac = pycolmap.RANSACOptions()
    ransac.max_error = 0.2
    sim3 = pycolmap.align_reconstruction_to_locations(rec, [im.name for im in reg], locs, 3, ransac)
    if sim3 is None:
        log.warning("%s: alignment to the capture positions failed", FAILED)
        return res
    rec.transform(sim3)
    centres = np.array([rec.images[im.image_id].projection_center() for im in reg])
    res.alignment_error_m = float(np.linalg.norm(centres - locs, axis=1).mean())
    res.reprojection_error_px = float(rec.compute_mean_reprojection_error())
    res.mean_gsd_m = mean_gsd(rec, camera)
    for sub in sparse.iterdir():
        shutil.rmtree(sub) if sub.is_dir() else sub.unlink()
    rec.write(sparse)
    res.status = "ok"
    res.reconstruction = rec
    log.info("SfM: %d/%d registered, %d points, reprojection %.3f px", res.n_registered, len(caps), res.n_points,
             res.reprojection_error_px)
    return res


def mean_gsd(rec, camera: Camera) -> float:
    """Mean over images of the median depth of their observed 3D points, over the focal length (m/px)."""
    gsds = []
    pts = {pid: p.xyz for pid, p in rec.points3D.items()}
    for im in rec.images.values():
        if not im.has_pose:
            continue
        ids = [p2d.point3D_id for p2d in im.points2D if p2d.has_point3D()]
        if not ids:
            continue
        X = np.array([pts[i] for i in ids])
        cfw = im.cam_from_world().matrix()
        z = (X @ cfw[:, :3].T + cfw[:, 3])[:, 2]
        gsds.append(np.median(z[z > 0]) / camera.fx)
    return float(np.mean(gsds)) if gsds else float("nan")
