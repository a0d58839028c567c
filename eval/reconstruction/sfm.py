"""Structure from motion with pycolmap on the CPU: flight images -> a registered, aligned sparse model.

Five steps, each a function: `extract` (SIFT; threads and image size in the config), `priors` (the
capture positions as given to reconstruction, `position_reported` with simulated RTK noise, written
as pose priors), `match` (spatial matching in 3D, `ignore_z=False`, between images within
`max_pair_distance_m`, with the images whose footprints overlap on the plan's targets added
(eval.reconstruction.pairs), or exhaustive for small sets), `map_images` (incremental mapping that uses
the position priors) and `align` (a Sim3 alignment of the model to the reported positions,
"positions imported" as in the paper). The camera is the plan's pinhole held fixed (`camera_model`
PINHOLE: exact only when the photographs have no lens of their own), self-calibrated from it (OPENCV; BROWN
then fits k3 too, eval.reconstruction.brown), the lens the photographs carry held fixed (FACTORY), or that
lens's focal length and principal point adjusted on the mapped model (FACTORY_REFINED) (eval.reconstruction.calibration).

When mapping fails, registers fewer than `min_registered_fraction` of the images, or gives a block that does
not hold the reported positions (aligned centres on average more than `max_alignment_sigmas` times the
declared RTK accuracy from them: a model bent or folded by wrong matches or a wrong lens, whose every
image may still be "registered"), the result's status is "aerial triangulation failed" with the reason;
nothing raises.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eval.reconstruction.adjust import adjust_with_priors
from eval.reconstruction.calibration import estimated, initial_camera
from sgpg.contract.files import redirect_fd
from sgpg.contract.paths import ReconFiles
from sgpg.contract.records import CaptureRecord
from sgpg.errors import InputError
from sgpg.geometry.camera import Camera
from sgpg.options import opt

log = logging.getLogger(__name__)

FAILED = "aerial triangulation failed"
STEPS = ("features", "matching", "mapping", "alignment")


@dataclass(frozen=True)
class SfMConfig:
    num_threads: int = opt(2, "threads of feature extraction, and of matching and mapping unless deterministic")
    max_image_size: int = opt(2432, "images are downscaled to this size (longer side) for SIFT, px: half the real "
                              "P4RTK's 4864; at 1,280 its 54 photographs of mini at 2 cm registered 38, at 2,432 all "
                              "54 (bench/results/real_camera.json); the _sim cameras are below it")
    max_num_features: int = opt(4096, "SIFT features per image (2,048 on zhlp's 520 images at 2 cm, about 3,200 an "
                                "image: SfM 431 s instead of 487 s but the whole stage 768 s instead of 780 s, the same "
                                "519 registered, F 95.53% against 95.50%; mini and town at 5 cm find fewer in most "
                                "images: kept at 4,096)")
    sift_first_octave: int = opt(0, "SIFT's first octave: 0 on the image as it is; -1 doubles it first (COLMAP's "
                                 "default: 5x the extraction time, 3x the sparse points, same F-score on mini)")
    exhaustive_below: int = opt(30, "fewer images than this are matched exhaustively")
    max_pair_distance_m: float = opt(40.0, "spatial matching: largest distance between matched images, m")
    max_neighbours: int = opt(15, "spatial matching: neighbours per image")
    pairing: str = opt("plan", "image pairs to match: plan (the images whose footprints around the plan's targets "
                       "overlap, eval.reconstruction.pairs, and the nearest centres), footprint (the first alone: on town's sgpg "
                       "plan 37% fewer pairs for the same 377/378 registered, but mini's sgpg-share plan then "
                       "registers 35 of 48 images instead of 42) or spatial (the second alone)",
                       choices=("spatial", "footprint", "plan"))
    footprint_axis_deg: float = opt(60.0, "plan pairing: largest angle between the optical axes of footprint partners, deg")
    min_registered_fraction: float = opt(0.5, "aerial triangulation fails below this share of registered images")
    max_alignment_sigmas: float = opt(10.0, "aerial triangulation fails when the aligned camera centres are on average "
                                      "farther than this many times the declared accuracy (|prior_sigma_m|, 4 cm) from "
                                      "the reported positions: good blocks sit at 0.02-0.03 m (0.5-0.8 x), zhlp's box "
                                      "plan at 53-53 seed 1 mapped 40 of 73 images 7.8 m off (188 x)")
    prior_sigma_m: tuple[float, float, float] = opt((0.02, 0.02, 0.03), "1-sigma of the position priors, m: what "
                                                    "the user declares for the aircraft's RTK (not the simulator's "
                                                    "truth, which adds a per-sortie bias and drift: sim.georef)")
    camera_model: str = opt("PINHOLE", "the camera SfM solves for: PINHOLE holds the plan's camera fixed (exact only "
                            "for the simulator's --lens none); OPENCV starts from the plan's nominal camera without "
                            "distortion, adjusts focal length, principal point and k1, k2, p1, p2 against the reported "
                            "positions, maps again with that lens and adjusts it once more (self_calibrate; "
                            "eval.reconstruction.calibration; FULL_OPENCV, with k3-k6 free too, registered "
                            "4 of mini's 63 images: not offered); FACTORY holds the lens the photographs carry fixed (a "
                            "P4RTK's factory calibration in its XMP DewarpData; here the flight's true lens, an "
                            "idealisation: a unit's factory values drift from its in-flight ones) as FULL_OPENCV, k1, k2, "
                            "p1, p2, k3 with k4-k6 at 0 (the plan's pinhole for a flight without a lens); BROWN "
                            "self-calibrates as OPENCV, then fits the five-term lens (k3 too, which OPENCV lacks: "
                            "eval.reconstruction.brown); FACTORY_REFINED starts from the factory lens, maps with it held "
                            "and adjusts its focal length and principal point on the whole model, its distortion kept "
                            "(what drifts in a unit: temperature and focus; a suite starts so from DewarpData)",
                            choices=("PINHOLE", "OPENCV", "BROWN", "FACTORY", "FACTORY_REFINED"), flag="sfm-camera")
    factory_error: tuple[float, float, float] | None = opt(
        None, "FACTORY and FACTORY_REFINED: the factory calibration's error against the lens in flight, focal length %, "
        "principal point x and y px (e.g. 0.3,4,-3); unset: none, an idealisation (a unit's factory values drift "
        "with temperature, focus and knocks; no published figure for how far is to hand)")
    seed: int = opt(0, "the random seed of matching's verification, mapping, triangulation and the lens adjustments")
    deterministic: bool = opt(True, "match, map and adjust on one thread, so that the same photographs give the same "
                              "model byte for byte (mini's demo flight twice: identical; on two threads the models "
                              "differed, and identical photographs of zhlp scored 3.9 points of F apart); the "
                              "threads then serve feature extraction alone. False: num_threads throughout, faster "
                              "mapping for a single run on many cores")
    use_gcp: bool = opt(True, "move the aligned model onto the ground control points when the flight has them "
                        "(flight/gcp.json, laid with --gcp N; eval.reconstruction.gcp)")
    mapper: str = opt("incremental", "incremental (COLMAP's mapper with the reported positions as priors) or global "
                      "(GLOMAP's rotation averaging and global positioning, pycolmap.global_mapping)",
                      choices=("incremental", "global"))
    global_tracks_per_view: int = opt(300, "global mapper: the longest tracks are kept until every image has this many "
                                      "for global positioning (0: all; all made the 20-image test model 45 s of its 64, "
                                      "300 takes 1.5 s for the same model); retriangulation restores the rest")
    ba_global_ratio: float = opt(1.1, "incremental mapping runs a global bundle adjustment each time the model grows by "
                                 "this factor (COLMAP's 1.1; 1.4 maps zhlp's 520 images at 2 cm in 70% of the time "
                                 "but cost town at 5 cm 1.2 points of F: kept at 1.1)")

    def __post_init__(self):
        if not 1.0 < self.ba_global_ratio <= 10.0:
            raise InputError(f"ba_global_ratio must be in (1, 10], got {self.ba_global_ratio}")
        if not self.max_alignment_sigmas > 0:
            raise InputError(f"max_alignment_sigmas must be positive, got {self.max_alignment_sigmas}")
        if self.global_tracks_per_view < 0:
            raise InputError(f"global_tracks_per_view must be 0 (all) or more, got {self.global_tracks_per_view}")
        if self.mapper not in MAPPERS:           # the CLI checks choices; a library caller may not
            raise InputError(f"sfm.mapper must be incremental or global, got {self.mapper!r}")


@dataclass
class SfMResult:
    status: str
    n_images: int
    n_registered: int = 0
    n_points: int = 0
    reprojection_error_px: float | None = None
    mean_gsd_m: float | None = None
    camera: dict | None = None                   # the camera the model solved for (calibration.estimated)
    alignment_error_m: float | None = None       # mean distance of aligned centres to the reported positions
    gcp: dict | None = None                      # what ground control did (eval.reconstruction.gcp.georegister)
    seconds: dict = field(default_factory=dict)
    reconstruction: object = None                # pycolmap.Reconstruction when ok

    def to_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "reconstruction"}


def colmap_log(path: Path):
    """COLMAP's own log (glog on stderr) goes to `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return redirect_fd(2, path)


def extract(db: Path, image_dir: Path, names: list[str], camera: Camera, cfg: SfMConfig, logfile: Path,
            lens: dict | None = None) -> None:
    import pycolmap

    reader = pycolmap.ImageReaderOptions()
    reader.camera_model, reader.camera_params = initial_camera(camera, cfg.camera_model, lens, cfg.factory_error)
    ext = pycolmap.FeatureExtractionOptions()
    ext.num_threads = cfg.num_threads
    ext.max_image_size = cfg.max_image_size
    ext.sift.max_num_features = cfg.max_num_features
    ext.sift.first_octave = cfg.sift_first_octave
    ext.use_gpu = False
    with colmap_log(logfile):
        pycolmap.Database.open(db).close()        # the images entered in name order first: the extractor's threads
        pycolmap.import_images(db, image_dir, camera_mode=pycolmap.CameraMode.SINGLE, image_names=names,
                               options=reader)    # numbered them in the order they finished, the mapper then differed
        pycolmap.extract_features(db, image_dir, image_names=names, camera_mode=pycolmap.CameraMode.SINGLE,
                                  reader_options=reader, extraction_options=ext, device=pycolmap.Device.cpu)


def priors(db_path: Path, by_name: dict[str, CaptureRecord], cfg: SfMConfig) -> None:
    """Pose priors from the reported (noisy) capture positions."""
    import pycolmap

    cov = np.diag(np.square(cfg.prior_sigma_m))
    db = pycolmap.Database.open(db_path)
    try:
        for image in db.read_all_images():
            prior = pycolmap.PosePrior()
            prior.position = np.asarray(by_name[image.name].position_reported, float)
            prior.position_covariance = cov
            prior.coordinate_system = pycolmap.PosePriorCoordinateSystem.CARTESIAN
            prior.corr_data_id = image.data_id
            db.write_pose_prior(prior)
    finally:
        db.close()


def solver_threads(cfg: SfMConfig) -> int:
    """Threads of matching, mapping and adjustment: one when deterministic."""
    return 1 if cfg.deterministic else cfg.num_threads


def verification(cfg: SfMConfig):
    """The two-view geometry options of matching: its RANSAC seeded (`seed`; COLMAP's default, -1, draws a new seed
    each run, so the same photographs gave other matches and another model)."""
    import pycolmap

    opts = pycolmap.TwoViewGeometryOptions()
    opts.ransac.random_seed = cfg.seed
    return opts


def match(db: Path, caps: list[CaptureRecord], cfg: SfMConfig, logfile: Path, camera: Camera | None = None,
          targets: dict[int, np.ndarray] | None = None) -> None:
    """Exhaustive below `exhaustive_below` images; else footprint and spatial pairs (plan), one kind alone;
    spatial when the plan's targets are not known."""
    import pycolmap

    mopt = pycolmap.FeatureMatchingOptions()
    mopt.num_threads = solver_threads(cfg)
    mopt.use_gpu = False
    with colmap_log(logfile):
        if len(caps) < cfg.exhaustive_below:
            pycolmap.match_exhaustive(db, matching_options=mopt, verification_options=verification(cfg),
                                      device=pycolmap.Device.cpu)
        elif cfg.pairing in ("plan", "footprint") and targets and camera is not None:
            pairing = pycolmap.ImportedPairingOptions()
            pairing.match_list_path = str(_plan_pairs(db.parent / "pairs.txt", caps, camera, cfg, targets))
            pycolmap.match_image_pairs(db, matching_options=mopt, pairing_options=pairing,
                                       verification_options=verification(cfg), device=pycolmap.Device.cpu)
        else:
            pair = pycolmap.SpatialPairingOptions()
            pair.ignore_z = False
            pair.max_distance = cfg.max_pair_distance_m
            pair.max_num_neighbors = cfg.max_neighbours
            pycolmap.match_spatial(db, matching_options=mopt, pairing_options=pair,
                                   verification_options=verification(cfg), device=pycolmap.Device.cpu)


def _plan_pairs(path: Path, caps: list[CaptureRecord], camera: Camera, cfg: SfMConfig,
                targets: dict[int, np.ndarray]) -> Path:
    from eval.reconstruction.pairs import footprint_pairs, spatial_pairs, write_pairs

    centres = np.array([c.position_reported for c in caps], float)
    tg = np.array([targets.get(c.viewpoint_id, c.position_reported) for c in caps], float)
    half_fov = float(np.arctan(camera.width / (2.0 * camera.fx)))
    pairs = spatial_pairs(centres, cfg.max_neighbours, cfg.max_pair_distance_m) if cfg.pairing == "plan" else set()
    spatial = len(pairs)
    pairs |= footprint_pairs(centres, np.array([c.yaw_deg for c in caps]), np.array([c.pitch_deg for c in caps]), tg,
                             half_fov, cfg.max_neighbours, cfg.footprint_axis_deg)
    log.info("matching %d pairs: %d spatial, %d more from the footprints", len(pairs), spatial, len(pairs) - spatial)
    write_pairs(path, [c.image_name for c in caps], pairs)
    return path


PLAUSIBLE_SHIFT = 0.05        # a self-calibrated focal length or principal point this far (share of the width) from
PLAUSIBLE_K = 1.0             # the nominal one, or a distortion coefficient beyond this, is a diverged adjustment


def plausible(nominal: np.ndarray, refined: np.ndarray, width: int) -> bool:
    """Whether a refined camera (fx, fy, cx, cy, k...) is a lens and not a diverged adjustment."""
    if not np.isfinite(refined).all():
        return False
    focal = np.abs(refined[:2] / nominal[:2] - 1.0).max()
    centre = np.abs(refined[2:4] - nominal[2:4]).max() / width
    return bool(focal <= PLAUSIBLE_SHIFT and centre <= PLAUSIBLE_SHIFT and np.abs(refined[4:]).max(initial=0) <= PLAUSIBLE_K)


def pose_priors(db: Path):
    """The reported positions as the database holds them (pycolmap PosePrior list)."""
    import pycolmap

    database = pycolmap.Database.open(db)
    try:
        return database.read_all_pose_priors()
    finally:
        database.close()


def five_term(rec, db: Path, logfile: Path, cfg: SfMConfig | None = None):
    """The self-calibrated model with its camera as the five-term lens (eval.reconstruction.brown)."""
    from eval.reconstruction.brown import with_k3

    cfg = cfg or SfMConfig()
    return with_k3(rec, pose_priors(db), quiet=lambda: colmap_log(logfile), threads=solver_threads(cfg), seed=cfg.seed)


def adjusted_with_lens(first, db: Path, logfile: Path, distortion: bool = True, cfg: SfMConfig | None = None):
    """A copy of the model `first` bundle-adjusted with focal length, principal point and distortion free and the
    reported positions as priors, or None when the lens it gives is implausible (`first` is left as it was). The priors
    hold the scale: without them the adjustment trades the focal length against the flying height (on zhlp's
    box plan at 53-53, seed 1, fx +9.5% and fy +14%, rejected; with them 0.2% from the true lens). distortion
    False: focal length and principal point alone (a factory lens's distortion kept: FACTORY_REFINED)."""
    import pycolmap

    cfg = cfg or SfMConfig()
    trial = pycolmap.Reconstruction(first)
    cid, cam = next(iter(trial.cameras.items()))
    nominal = np.array(cam.params, float)
    adjust_with_priors(trial, pose_priors(db), focal=True, centre=True, distortion=distortion,
                       quiet=lambda: colmap_log(logfile), threads=solver_threads(cfg), seed=cfg.seed)
    p = np.asarray(trial.cameras[cid].params, float)
    if plausible(nominal, p, cam.width):
        return trial
    log.warning("self-calibration: the lens the first model gives is implausible (%s: focal or centre moved by over "
                "%.0f%%, or |k| > %g; views too alike, e.g. all nadir over flat ground); the model's camera is kept",
                p.round(4), 100 * PLAUSIBLE_SHIFT, PLAUSIBLE_K)
    return None


def self_calibrate(db: Path, image_dir: Path, sparse: Path, cfg: SfMConfig, logfile: Path, first):
    """The second pass of a self-calibration: the model mapped with the nominal camera held fixed (`first`) gives
    the lens in one bundle adjustment (adjusted_with_lens); the database's camera takes it, the matches are
    verified again under it (the first verification, distortion-blind, dropped the matches of the frame's outer
    part), the images are mapped again with that lens held fixed, and the lens is adjusted once more on the whole
    second model. The lens is never refined while the block grows: from the initial pair on, with nothing yet to
    hold it, the focal length collapsed (zhlp's box plan at 60-60: 3,680 px to 285, every other image then refused
    as a bogus camera, 4 of 91 registered; held fixed, 82). The model kept: the second when it registers at least
    the first's images (adjusted again when that lens is plausible), else the first adjusted, or the first as it
    was when its lens is implausible."""
    import pycolmap

    adjusted = adjusted_with_lens(first, db, logfile, cfg=cfg)
    if adjusted is None:
        return first
    cid, cam = next(iter(adjusted.cameras.items()))
    with colmap_log(logfile):
        database = pycolmap.Database.open(db)
        try:
            stored = database.read_camera(cid)
            stored.params = cam.params
            database.update_camera(stored)
            database.clear_two_view_geometries()
        finally:
            database.close()
        verifier = pycolmap.GeometricVerifierOptions()
        verifier.num_threads = solver_threads(cfg)
        pycolmap.geometric_verification(db, verifier_options=verifier, two_view_geometry_options=verification(cfg))
    log.info("self-calibration: lens from the fixed-camera model %s; matches verified again", cam.params.round(4))
    second = map_images(db, image_dir, sparse, cfg, logfile)
    if second is not None and second.num_reg_images() >= first.num_reg_images():
        return adjusted_with_lens(second, db, logfile, cfg=cfg) or second
    log.warning("self-calibration: the second mapping registered %s of the first's %d images; the first is kept, "
                "with the lens from its adjustment", "none" if second is None else second.num_reg_images(),
                first.num_reg_images())
    return adjusted


def _incremental(pycolmap, cfg: SfMConfig):
    popt = pycolmap.IncrementalPipelineOptions()
    popt.num_threads = solver_threads(cfg)
    popt.use_prior_position = True
    popt.ba_refine_focal_length = popt.ba_refine_principal_point = popt.ba_refine_extra_params = False
    popt.random_seed = popt.mapper.random_seed = popt.triangulation.random_seed = cfg.seed   # -1 in each: a new draw
    popt.mapper.num_threads = solver_threads(cfg)
    popt.multiple_models = False
    popt.ba_global_frames_ratio = cfg.ba_global_ratio
    popt.ba_global_points_ratio = cfg.ba_global_ratio
    return pycolmap.incremental_mapping, popt


def _global(pycolmap, cfg: SfMConfig):
    popt = pycolmap.GlobalPipelineOptions()
    popt.num_threads = popt.mapper.num_threads = solver_threads(cfg)
    popt.random_seed = popt.mapper.random_seed = cfg.seed
    popt.multiple_models = False
    ba = popt.mapper.bundle_adjustment
    ba.refine_focal_length = ba.refine_principal_point = ba.refine_extra_params = False
    ba.ceres.use_gpu = popt.mapper.global_positioning.use_gpu = False
    if cfg.global_tracks_per_view:
        popt.mapper.track_required_tracks_per_view = cfg.global_tracks_per_view
    return pycolmap.global_mapping, popt


MAPPERS = {"incremental": _incremental, "global": _global}


def map_images(db: Path, image_dir: Path, sparse: Path, cfg: SfMConfig, logfile: Path):
    """The largest model of the configured mapper (incremental or global), the camera held fixed (a lens is
    adjusted on a whole model: self_calibrate), or None."""
    import pycolmap

    mapping, popt = MAPPERS[cfg.mapper](pycolmap, cfg)
    try:
        with colmap_log(logfile):
            models = mapping(db, image_dir, sparse, popt)
    except Exception as exc:          # pycolmap raises on degenerate input; a failed AT is a result
        log.warning("mapping failed: %s", exc)
        return None
    return max(models.values(), key=lambda r: r.num_reg_images()) if models else None


def align(rec, by_name: dict[str, CaptureRecord]) -> float | None:
    """Sim3-align `rec` to the reported positions in place; the mean residual (m), or None on failure."""
    import pycolmap

    reg = [im for im in rec.images.values() if im.has_pose]
    locs = np.array([by_name[im.name].position_reported for im in reg])
    ransac = pycolmap.RANSACOptions()
    ransac.max_error = 0.2
    sim3 = pycolmap.align_reconstruction_to_locations(rec, [im.name for im in reg], locs, 3, ransac)
    if sim3 is None:
        return None
    rec.transform(sim3)
    centres = np.array([rec.images[im.image_id].projection_center() for im in reg])
    return float(np.linalg.norm(centres - locs, axis=1).mean())


def off_positions(error_m: float, cfg: SfMConfig) -> str | None:
    """Why a block whose aligned centres sit `error_m` (mean) from the reported positions failed, or None."""
    sigma = float(np.linalg.norm(cfg.prior_sigma_m))
    if error_m <= cfg.max_alignment_sigmas * sigma:
        return None
    return (f"the model does not hold the reported positions: its centres are {error_m:.2f} m from them on average, "
            f"{error_m / sigma:.0f} x the declared {sigma:.2f} m")


def run_sfm(caps: list[CaptureRecord], image_dir: Path, camera: Camera, out_dir: Path, config: SfMConfig = SfMConfig(),
            progress=None, targets: dict[int, np.ndarray] | None = None, gcps: dict | None = None,
            lens: dict | None = None) -> SfMResult:
    """Reconstruct the captures; writes out_dir/{database.db, sparse/, colmap.log} (out_dir fresh).
    targets: the plan's target per viewpoint id (for footprint pairing); gcps: ground control
    (eval.reconstruction.gcp.read_gcps) the aligned model is moved onto; lens: the lens the photographs carry
    (sim.lens.Lens.to_dict), which camera_model FACTORY holds fixed."""
    out_dir = Path(out_dir)
    files = ReconFiles(out_dir)
    sparse = files.sparse
    sparse.mkdir(parents=True, exist_ok=True)
    by_name = {c.image_name: c for c in caps}
    res = SfMResult(FAILED, len(caps))
    if len(caps) < 3:
        log.warning("only %d images: nothing to triangulate", len(caps))
        return res
    db, logfile, t = files.database, files.colmap_log, res.seconds

    def step(k: int, run) -> object:
        if progress:
            progress(k, len(STEPS), STEPS[k])
        t0 = time.perf_counter()
        out = run()
        t[f"{STEPS[k]}_s"] = t.get(f"{STEPS[k]}_s", 0.0) + time.perf_counter() - t0
        return out

    step(0, lambda: (extract(db, image_dir, list(by_name), camera, config, logfile, lens), priors(db, by_name, config)))
    step(1, lambda: match(db, caps, config, logfile, camera, targets))
    rec = step(2, lambda: map_images(db, image_dir, sparse, config, logfile))
    if rec is not None and config.camera_model in ("OPENCV", "BROWN"):
        first = rec
        rec = step(2, lambda: self_calibrate(db, image_dir, sparse, config, logfile, first))
    if rec is not None and config.camera_model == "FACTORY_REFINED" and lens:
        mapped = rec
        rec = step(2, lambda: adjusted_with_lens(mapped, db, logfile, distortion=False, cfg=config) or mapped)
    if rec is not None and config.camera_model == "BROWN":
        calibrated = rec
        rec = step(2, lambda: five_term(calibrated, db, logfile, config))
    if rec is None:
        log.warning("%s: no model", FAILED)
        return res
    res.n_registered, res.n_points = int(rec.num_reg_images()), int(rec.num_points3D())
    if res.n_registered < max(3, config.min_registered_fraction * len(caps)):
        log.warning("%s: %d of %d images registered", FAILED, res.n_registered, len(caps))
        return res
    res.alignment_error_m = step(3, lambda: align(rec, by_name))
    if res.alignment_error_m is None:
        log.warning("%s: alignment to the capture positions failed", FAILED)
        return res
    off = off_positions(res.alignment_error_m, config)
    if off:
        res.status = f"{FAILED} ({off})"
        log.warning("%s", res.status)
        return res
    if gcps is not None:
        from eval.reconstruction.gcp import georegister

        res.gcp = step(3, lambda: georegister(rec, gcps))
    res.reprojection_error_px = float(rec.compute_mean_reprojection_error())
    res.camera = estimated(rec)
    res.mean_gsd_m = mean_gsd(rec, camera)
    for sub in sparse.iterdir():
        import shutil

        shutil.rmtree(sub) if sub.is_dir() else sub.unlink()
    rec.write(sparse)
    res.status, res.reconstruction = "ok", rec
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
