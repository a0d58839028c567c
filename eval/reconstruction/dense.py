"""Dense reconstruction on the CPU: per-image depth from rectified stereo, checked across views, fused.

The reference images are every registered image with stereo neighbours, or with `reference_cover`
N a greedy subset in which every cell of the sparse model is seen by N references (eval.reconstruction.dense_refs).
For every reference image up to `n_neighbours` (4) neighbours are chosen from the sparse
model (most shared 3D points, a parallax of `min_parallax_deg`..`max_parallax_deg`, optical axes
within `max_axis_angle_deg`, a mostly sideways baseline). At the planner's 53% overlap two
neighbours on opposite sides see disjoint halves of the reference, so four are taken. Each pair is
rectified from the SfM poses at the images' focal length onto the part of the reference the neighbour can match,
and matched with semi-global block matching (cv2.StereoSGBM) over the disparity range the pair's sparse points
span (eval.reconstruction.pair_stereo). Low-texture pixels (local grey-level standard deviation under
`min_texture`) are masked, as SGBM invents depth on flat colour. Each disparity map is turned into
depth in the reference camera; a pixel is kept only where at least `min_agree` (2) of the
neighbours' depths agree within `consistency` of the depth (multi-view consistency), and takes
their median. Points from all references are fused on a `voxel_m` grid (the model's GSD unless set)
in chunks of bounded size (eval.reconstruction.voxels: the same centroids as one pass, in a fraction of the memory; a
single pass at 1 cm over 650 town images took 24 GB) and written as recon/dense.ply with colours.

On a CUDA machine `method="patchmatch"` uses COLMAP's PatchMatch stereo (package pycolmap-cuda12);
it is only called after a CUDA device has been confirmed, since that package aborts the process in
patch-match without a GPU.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy import sparse

from eval.reconstruction.dense_refs import select_references
from eval.reconstruction.pair_stereo import SGBM_MODES, pair_depth
from eval.reconstruction.voxels import VoxelFusion
from sgpg.errors import InputError
from sgpg.geometry.camera import opencv_K
from sgpg.options import opt
from sgpg.reconstructability.pairs import (
    DENSE_MAX_FORWARD,
    MAX_AXIS_ANGLE_DEG,
    MAX_PARALLAX_DEG,
    MIN_PARALLAX_DEG,
    PairRules,
    parallax_deg,
    stereo_pair,
)

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class DenseConfig:
    method: str = opt("sgbm", "dense stereo: sgbm (OpenCV, CPU) or patchmatch (COLMAP, CUDA only)",
                      choices=("sgbm", "patchmatch"))
    min_parallax_deg: float = opt(MIN_PARALLAX_DEG, "smallest parallax of a stereo pair, deg")
    max_parallax_deg: float = opt(MAX_PARALLAX_DEG, "largest parallax of a stereo pair, deg")
    max_axis_angle_deg: float = opt(MAX_AXIS_ANGLE_DEG, "largest angle between a pair's optical axes, deg")
    min_texture: float = opt(4.0, "pixels with a local grey-level standard deviation below this are masked")
    consistency: float = opt(0.01, "depths agree within this share of the depth")
    pixel_step: int = opt(1, "keep the depth of every pixel_step-th pixel in each direction (2: a quarter of the "
                          "points, for large flights)")
    voxel_m: float | None = opt(None, "fusion voxel size, m (default: the model's ground sampling distance, at "
                                "least 1 cm; 1 cm at a 5 cm GSD keeps every pixel of every depth map: 650 town images "
                                "then passed 23 GB)")
    n_neighbours: int = opt(4, "stereo neighbours per reference image")
    min_agree: int = opt(2, "neighbours whose depths must agree for a pixel to be kept")
    block: int = opt(5, "SGBM block size, px")
    sgbm_mode: str = opt("3way", "OpenCV SGBM mode: 3way (fastest; mini F 95.2% as with sgbm's 95.0%), sgbm (5 "
                         "directions), hh (8 directions, slowest)",
                         choices=tuple(SGBM_MODES))
    max_disparities: int = opt(2048, "SGBM's largest disparity range, px (beyond it a pair's near end is cut; the "
                               "real P4RTK's pairs at 53% overlap span up to 2,200 px at half size, 1,100 at a "
                               "quarter)")
    span_margin: float = opt(0.2, "the disparity search runs from the depth of the pair's 99th-percentile sparse point "
                             "/ (1 - m) to its 1st-percentile one / (1 + m). 0.05 on the demo's SfM model: dense 124 s "
                             "instead of 146 s (SGBM is three quarters of dense), F at 0.1 m 97.17% instead of 97.42% "
                             "(precision 95.3% instead of 95.8%: a pixel beyond the span takes a wrong disparity in it)")
    threads: int = opt(2, "OpenCV threads")
    max_gsd_m: float = opt(0.0, "stereo on images downscaled by the largest power of two that keeps the model's GSD at "
                           "or below this, m (0: full size, the default; 0.05, the evaluation's voxel: zhlp's 520 "
                           "images at 2 cm run dense in 56 s instead of 269 s, F at 0.1 m 92.7% instead of 95.4%, "
                           "bench/micro/speed_steps.py)")
    max_image_px: int = opt(1216, "stereo on images halved until their longer side is at most this, px (0: full "
                            "size): the real P4RTK's 4864 x 3648 at a quarter. On zhlp's box plan at 53-53 (clean, "
                            "seed 0, one SfM model) a quarter scored F 82.6% at 0.1 m against half size's 82.1% in a "
                            "quarter of the time (455 s against 1,887 s, shared machine), and 17.6% at 0.02 m against "
                            "46.2%: set 2432 for fine thresholds. The _sim cameras are below it")
    reference_cover: int = opt(0, "reference images: 0 takes every registered image with stereo neighbours; N takes "
                               "a greedy subset in which every cell of the sparse model is seen by N references "
                               "(or by all that see it; eval.reconstruction.dense_refs)")
    reference_cell_gsd: float = opt(20.0, "side of reference_cover's cells, in ground sampling distances")
    max_images: int | None = opt(None, "reference images to process (default all; fewer for quick looks)",
                                 flag="dense-max-images", metavar="N")

    @property
    def pairs(self) -> PairRules:
        """Its stereo pair rules (sgpg.reconstructability.pairs, the planners' too), with the forward limit of
        rectification."""
        return PairRules(self.min_parallax_deg, self.max_parallax_deg, self.max_axis_angle_deg, DENSE_MAX_FORWARD)

    def __post_init__(self):
        if not 0.0 <= self.max_gsd_m <= 1.0:
            raise InputError(f"dense.max_gsd_m must be in [0, 1] m, got {self.max_gsd_m}")
        if self.max_image_px < 0 or 0 < self.max_image_px < 256:
            raise InputError(f"dense.max_image_px must be 0 (full size) or at least 256, got {self.max_image_px}")
        if self.max_disparities < 16 or self.max_disparities % 16:
            raise InputError(f"dense.max_disparities must be a multiple of 16 from 16, got {self.max_disparities}")
        if not 0.0 <= self.span_margin < 1.0:
            raise InputError(f"dense.span_margin must be in [0, 1), got {self.span_margin}")
        if self.reference_cover < 0:
            raise InputError(f"dense.reference_cover must be 0 (all) or more, got {self.reference_cover}")
        if not self.reference_cell_gsd > 0:
            raise InputError(f"dense.reference_cell_gsd must be above 0, got {self.reference_cell_gsd}")


@dataclass
class DenseResult:
    status: str
    n_points: int
    n_references: int
    seconds: float
    path: str | None = None
    scale: float | None = None                  # the images' size for stereo (stereo_scale)
    stereo_gsd_m: float | None = None           # the model's GSD at that size: a stereo pixel's footprint


def cuda_available() -> bool:
    try:
        import pycolmap

        return bool(getattr(pycolmap, "has_cuda", False))
    except ImportError:
        return False


def _shared_points(obs: list[np.ndarray]) -> sparse.csr_matrix:
    """(n, n) sparse counts of the 3D points each two images both observe (one sparse product; the
    pairwise set intersections it replaces were quadratic in Python: minutes beyond 500 images)."""
    rows = np.repeat(np.arange(len(obs)), [len(o) for o in obs])
    cols = np.concatenate(obs) if obs else np.zeros(0, np.int64)
    _, cols = np.unique(cols, return_inverse=True)
    inc = sparse.csr_matrix((np.ones(len(rows), np.int32), (rows, cols)), shape=(len(obs), int(cols.max(initial=-1)) + 1))
    return (inc @ inc.T).tocsr()


def _pairs(rec, cfg: DenseConfig) -> dict[int, list[int]]:
    """Best neighbours (up to n_neighbours, at least min_agree) per registered image: images sharing at
    least 30 sparse points, within the parallax and axis-angle ranges, not moving forward."""
    images = {i: im for i, im in rec.images.items() if im.has_pose}
    ids = list(images)
    obs = [np.array(sorted({p.point3D_id for p in images[i].points2D if p.has_point3D()}), np.int64) for i in ids]
    shared = _shared_points(obs)
    centres = {i: images[i].projection_center() for i in ids}
    rots = {i: images[i].cam_from_world().rotation.matrix() for i in ids}
    pts = {pid: p.xyz for pid, p in rec.points3D.items()}
    out = {}
    for a, i in enumerate(ids):
        if not len(obs[a]):
            continue
        focus = np.median(np.array([pts[p] for p in obs[a]]), axis=0)
        row = shared.getrow(a)
        keep = (row.indices != a) & (row.data >= 30)
        others, counts = [ids[b] for b in row.indices[keep]], row.data[keep]
        if not others:
            continue
        cj = np.array([centres[j] for j in others])
        ok = stereo_pair(focus, centres[i], rots[i][2], cj, np.array([rots[j][2] for j in others]), cfg.pairs)
        par = parallax_deg(focus, centres[i], cj)
        cands = [(int(n) * min(pr, 15.0), j) for n, pr, j, good in zip(counts, par, others, ok) if good]
        if len(cands) >= cfg.min_agree:
            out[i] = [j for _, j in sorted(cands, reverse=True)[:cfg.n_neighbours]]
    return out


def seen_points(rec, i: int) -> np.ndarray:
    """(n, 3) world positions of the sparse points image i observes."""
    ids = [p.point3D_id for p in rec.images[i].points2D if p.has_point3D()]
    return np.array([rec.points3D[k].xyz for k in ids]).reshape(-1, 3)


def _depth_from_pair(rec, i: int, j: int, gray_i, gray_j, K, cfg: DenseConfig, X: np.ndarray) -> np.ndarray:
    """Depth map (h, w) in reference camera i from the pair (i, j) of grey images (eval.reconstruction.pair_stereo);
    K in OpenCV's pixel convention (see opencv_K); X: seen_points(rec, i), gathered once for all its pairs."""
    return pair_depth(rec.images[i].cam_from_world().matrix(), rec.images[j].cam_from_world().matrix(), gray_i,
                      gray_j, K, cfg, X)


def _masked_median(maps: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per pixel, the median of maps (k, h, w) where mask is set (NaN where none is): what
    np.nanmedian gives, by one sort along the k axis (nanmedian's per-pixel path was 56% of dense)."""
    vals = np.sort(np.where(mask, maps, np.inf), axis=0)          # the masked values first, in order
    n = mask.sum(axis=0)
    lo = np.take_along_axis(vals, np.maximum((n - 1) // 2, 0)[None], axis=0)[0]
    hi = np.take_along_axis(vals, np.maximum(n // 2, 0)[None], axis=0)[0]
    with np.errstate(invalid="ignore"):
        med = (lo + hi) / np.float32(2) if vals.dtype == np.float32 else (lo + hi) / 2
    return np.where(n > 0, med, np.nan).astype(maps.dtype)


def consistent_depth(maps: np.ndarray, tol: float, min_agree: int) -> tuple[np.ndarray, np.ndarray]:
    """Median depth of the largest group of maps (k, h, w) within `tol` (relative) of one member (the
    first such member on ties), and the mask of pixels where that group has at least `min_agree` members.
    The group is found first and its median taken once (one sort instead of one per member)."""
    k = len(maps)
    best_n = np.zeros(maps.shape[1:], np.int32)
    best_a = np.zeros(maps.shape[1:], np.int64)
    with np.errstate(invalid="ignore"):
        for a in range(k):
            n = (np.abs(maps - maps[a]) <= tol * maps[a]).sum(axis=0)     # NaN compares False
            better = n > best_n
            best_a = np.where(better, a, best_a)
            best_n = np.where(better, n, best_n)
        centre = np.take_along_axis(maps, best_a[None], axis=0)[0]
        z = _masked_median(maps, np.abs(maps - centre) <= tol * centre)
    return np.where(best_n > 0, z, np.nan).astype(maps.dtype), best_n >= min_agree


def run_patchmatch(sparse_dir: Path, image_dir: Path, out_path: Path, cfg: DenseConfig) -> DenseResult:
    """COLMAP PatchMatch stereo + fusion (CUDA builds of pycolmap only; the caller checks cuda_available)."""
    import pycolmap

    t0 = time.perf_counter()
    ws = Path(out_path).parent / "mvs"
    pycolmap.undistort_images(ws, sparse_dir, image_dir)
    opts = pycolmap.PatchMatchOptions()
    opts.geom_consistency = True
    pycolmap.patch_match_stereo(ws, options=opts)
    fused = pycolmap.stereo_fusion(out_path, ws)
    n = len(fused.points3D) if hasattr(fused, "points3D") else 0
    return DenseResult("ok", n, 0, time.perf_counter() - t0, str(out_path))


def _known(gsd_m: float | None) -> bool:
    """A ground sampling distance the model reports (not missing, finite, above 0)."""
    return gsd_m is not None and bool(np.isfinite(gsd_m)) and gsd_m > 0


def stereo_scale(cfg: DenseConfig, gsd_m: float | None, long_side_px: int | None = None) -> float:
    """The factor (1, 1/2, 1/4, ...) images are resized by for stereo: the smaller of the downscale that keeps
    the GSD at or below max_gsd_m (1 when the GSD is unknown or already coarser) and the one that brings the
    image's longer side to max_image_px."""
    s = 1.0
    if cfg.max_gsd_m and _known(gsd_m):
        while gsd_m / s * 2 <= cfg.max_gsd_m:
            s /= 2
    if cfg.max_image_px and long_side_px:
        while long_side_px * s > cfg.max_image_px:
            s /= 2
    return s


def _gsd_or(gsd_m: float | None, default: float) -> float:
    return gsd_m if _known(gsd_m) else default


def fusion_voxel(cfg: DenseConfig, gsd_m: float | None, long_side_px: int | None = None) -> float:
    """The fusion voxel: as configured, or the GSD of the images stereo runs on, at least 1 cm."""
    if cfg.voxel_m is not None:
        return cfg.voxel_m
    if not _known(gsd_m):
        return 0.01
    return max(0.01, gsd_m / stereo_scale(cfg, gsd_m, long_side_px))


def scaled_K(K: np.ndarray, s: float) -> np.ndarray:
    """COLMAP intrinsics of the image resized by s (pixel centres at +0.5: coordinates scale as they are)."""
    Ks = np.array(K, float)
    Ks[:2] *= s
    return Ks


def run_dense(rec, image_dir: Path, K: np.ndarray, out_path: Path, cfg: DenseConfig = DenseConfig(),
              progress=None, sparse_dir: Path | None = None, gsd_m: float | None = None,
              undistort=None) -> DenseResult:
    """Fused dense cloud of a registered sparse model `rec` (pycolmap.Reconstruction), written to out_path;
    gsd_m: the model's ground sampling distance (sizes the fusion voxel); undistort: image -> image at the
    pinhole K, for a model that solved for lens distortion."""
    t0 = time.perf_counter()
    if cfg.method == "patchmatch":
        # guarded: pycolmap-cuda12 aborts the whole process in patch-match when no GPU is present
        if not cuda_available():
            raise RuntimeError("PatchMatch stereo needs CUDA (pycolmap-cuda12 on a GPU machine); use method sgbm")
        if sparse_dir is None:
            raise RuntimeError("PatchMatch stereo needs the sparse model folder")
        if undistort is not None:
            raise RuntimeError("PatchMatch stereo here reads the images as they are: use a PINHOLE SfM camera")
        return run_patchmatch(Path(sparse_dir), Path(image_dir), Path(out_path), cfg)
    cv2.setNumThreads(cfg.threads)
    pairs = _pairs(rec, cfg)
    cam0 = next(iter(rec.cameras.values()), None)
    long_side = max(cam0.width, cam0.height) if cam0 is not None else None
    scale = stereo_scale(cfg, gsd_m, long_side)
    K = scaled_K(K, scale)
    Kcv = opencv_K(K)
    points = {i: seen_points(rec, i) for i in pairs}
    refs = select_references(points, cfg.reference_cover, cfg.reference_cell_gsd * _gsd_or(gsd_m, 0.05))
    refs = refs[: cfg.max_images] if cfg.max_images else refs
    cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def image(k):
        """Image k as stereo takes it (undistorted, resized), in colour and in grey."""
        if k not in cache:
            img = cv2.imread(str(Path(image_dir) / rec.images[k].name), cv2.IMREAD_COLOR)
            if img is None:
                raise InputError(f"cannot read image {Path(image_dir) / rec.images[k].name}")
            if undistort is not None:
                img = undistort(img)
            if scale != 1.0:
                h, w = img.shape[:2]
                img = cv2.resize(img, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
            cache[k] = img, cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
            if len(cache) > 8:
                cache.pop(next(iter(cache)))
        return cache[k]

    fusion = VoxelFusion(fusion_voxel(cfg, gsd_m, long_side))
    for n, i in enumerate(refs):
        ref, grey = image(i)
        maps = np.stack([_depth_from_pair(rec, i, j, grey, image(j)[1], Kcv, cfg, points[i]) for j in pairs[i]])
        z, agree = consistent_depth(maps, cfg.consistency, cfg.min_agree)
        if cfg.pixel_step > 1:                 # every pixel_step-th row and column: overlapping views fill in
            keep = np.zeros_like(agree)
            keep[::cfg.pixel_step, ::cfg.pixel_step] = True
            agree &= keep
        vv, uu = np.nonzero(agree)
        z = z[vv, uu]
        Xc = np.stack([(uu + 0.5 - K[0, 2]) / K[0, 0] * z, (vv + 0.5 - K[1, 2]) / K[1, 1] * z, z], axis=1)
        P = rec.images[i].cam_from_world().matrix()
        Xw = (Xc - P[:, 3]) @ P[:, :3]
        fusion.add(Xw, ref[vv, uu][:, ::-1] / 255.0)
        if progress:
            progress(n + 1, len(refs), "depth maps")
    import open3d as o3d

    points, colours = fusion.result()
    if len(points) == 0:
        return DenseResult("no dense points", 0, len(refs), time.perf_counter() - t0, scale=scale,
                           stereo_gsd_m=_stereo_gsd(gsd_m, scale))
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pc.colors = o3d.utility.Vector3dVector(colours)
    o3d.io.write_point_cloud(str(out_path), pc)
    dt = time.perf_counter() - t0
    log.info("dense: %d points from %d reference images of %d (scale %g) in %.1f s", len(pc.points), len(refs),
             len(pairs), scale, dt)
    return DenseResult("ok", len(pc.points), len(refs), dt, str(out_path), scale=scale,
                       stereo_gsd_m=_stereo_gsd(gsd_m, scale))


def _stereo_gsd(gsd_m: float | None, scale: float) -> float | None:
    return gsd_m / scale if _known(gsd_m) else None
