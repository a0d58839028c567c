"""Dense reconstruction on the CPU: per-image depth from rectified stereo, checked across views, fused.

The reference images are every registered image with stereo neighbours, or with `reference_cover`
N a greedy subset in which every cell of the sparse model is seen by N references (eval.reconstruction.dense_refs).
For every reference image up to `n_neighbours` (4) neighbours are chosen from the sparse
model (most shared 3D points, a parallax of `min_parallax_deg`..`max_parallax_deg`, optical axes
within `max_axis_angle_deg`, a mostly sideways baseline). At the planner's 53% overlap two
neighbours on opposite sides see disjoint halves of the reference, so four are taken. Each pair is rectified from the SfM poses (cv2.stereoRectify) and
matched with semi-global block matching (cv2.StereoSGBM) over the disparity range the pair's
sparse points span. Low-texture pixels (local grey-level standard deviation under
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

SGBM_MODES = {"sgbm": cv2.STEREO_SGBM_MODE_SGBM, "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY, "hh": cv2.STEREO_SGBM_MODE_HH}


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
                         choices=("sgbm", "3way", "hh"))
    max_disparities: int = opt(512, "SGBM's largest disparity range, px")
    threads: int = opt(2, "OpenCV threads")
    max_gsd_m: float = opt(0.0, "stereo on images downscaled by the largest power of two that keeps the model's GSD at "
                           "or below this, m (0: full size, the default; 0.05, the evaluation's voxel: zhlp's 520 "
                           "images at 2 cm run dense in 56 s instead of 269 s, F at 0.1 m 92.7% instead of 95.4%, "
                           "bench/micro/speed_steps.py)")
    max_image_px: int = opt(2432, "stereo on images halved until their longer side is at most this, px (0: full "
                            "size): the real P4RTK's 4864 x 3648 at 2 cm on mini ran dense in 597 s at half size "
                            "instead of 1,243 s at full, bench/results/real_camera.json; the _sim cameras are below it")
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


def _depth_from_pair(rec, i: int, j: int, img_i, img_j, K, cfg: DenseConfig, X: np.ndarray) -> np.ndarray:
    """Depth map (h, w) in reference camera i from the rectified pair (i, j); NaN where unknown.
    K is in OpenCV's pixel convention (see opencv_K); pixel (u, v) of the result is at index [v, u].
    X: seen_points(rec, i), gathered once by the caller for all of the reference's pairs."""
    h, w = img_i.shape[:2]
    Pi, Pj = rec.images[i].cam_from_world().matrix(), rec.images[j].cam_from_world().matrix()
    Ri, ti, Rj, tj = Pi[:, :3], Pi[:, 3], Pj[:, :3], Pj[:, 3]
    R = Rj @ Ri.T                       # cam j from cam i
    T = (tj - R @ ti).reshape(3, 1)
    D = np.zeros(5)
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(K, D, K, D, (w, h), R, T, alpha=1, flags=cv2.CALIB_ZERO_DISPARITY)
    f = P1[0, 0]
    if not (np.isfinite(f) and K[0, 0] / 3 < f < 3 * K[0, 0]):
        return np.full((h, w), np.nan, np.float32)       # rectification too distorted for this pair
    # stereoRectify makes the epipolar lines horizontal or vertical, whichever the baseline is closer to;
    # a vertical pair is matched on transposed images so that SGBM always searches along rows
    vertical = abs(P2[1, 3]) > abs(P2[0, 3])
    tx = P2[1, 3] if vertical else P2[0, 3]
    B = abs(tx / f)
    m1 = cv2.initUndistortRectifyMap(K, D, R1, P1, (w, h), cv2.CV_32FC1)
    m2 = cv2.initUndistortRectifyMap(K, D, R2, P2, (w, h), cv2.CV_32FC1)
    gi = cv2.cvtColor(img_i, cv2.COLOR_BGR2GRAY)
    gj = cv2.cvtColor(img_j, cv2.COLOR_BGR2GRAY)
    ri = cv2.remap(gi, *m1, cv2.INTER_LINEAR)
    rj = cv2.remap(gj, *m2, cv2.INTER_LINEAR)
    if vertical:
        ri, rj = np.ascontiguousarray(ri.T), np.ascontiguousarray(rj.T)
    # disparity range from the sparse points the reference image sees
    z = ((X @ Ri.T + ti) @ R1.T)[:, 2]
    z = z[z > 0]
    if len(z) < 20 or B < 1e-6:
        return np.full((h, w), np.nan, np.float32)
    dmin = max(0.0, f * B / np.percentile(z, 99) * 0.8)
    dmax = f * B / np.percentile(z, 1) * 1.2
    swapped = tx > 0                    # camera j before i along the rectified axis: match the other way
    if swapped:
        ri, rj = cv2.flip(ri, 1), cv2.flip(rj, 1)
    width = ri.shape[1]
    lo = int(np.floor(dmin))
    n = int(np.ceil((dmax - lo) / 16.0)) * 16
    n = max(16, min(n, cfg.max_disparities))
    if lo + n > width - cfg.block:
        return np.full((h, w), np.nan, np.float32)
    sgbm = cv2.StereoSGBM_create(minDisparity=lo, numDisparities=n, blockSize=cfg.block,
                                 P1=8 * cfg.block ** 2, P2=32 * cfg.block ** 2, disp12MaxDiff=1,
                                 uniquenessRatio=10, speckleWindowSize=100, speckleRange=2,
                                 mode=SGBM_MODES[cfg.sgbm_mode])
    disp = sgbm.compute(ri, rj).astype(np.float32) / 16.0
    if swapped:
        disp = cv2.flip(disp, 1)
        ri = cv2.flip(ri, 1)
    mean = cv2.blur(ri.astype(np.float32), (7, 7))
    var = cv2.blur(ri.astype(np.float32) ** 2, (7, 7)) - mean ** 2
    valid = (disp > lo) & (np.sqrt(np.maximum(var, 0)) >= cfg.min_texture) & (ri > 0)
    if vertical:
        disp, valid = disp.T, valid.T
    depth_rect = np.where(valid, f * B / np.maximum(disp, 1e-6), np.nan)
    # back to the original reference camera: rectified ray (u, v, 1) * depth -> R1^T -> project with K
    vv, uu = np.nonzero(valid)
    zr = depth_rect[vv, uu]
    Xr = np.stack([(uu - P1[0, 2]) / f * zr, (vv - P1[1, 2]) / P1[1, 1] * zr, zr], axis=1)
    Xc = Xr @ R1                        # R1 maps original camera to rectified: X_orig = R1^T X_rect
    ok = Xc[:, 2] > 0
    Xc = Xc[ok]
    u = K[0, 0] * Xc[:, 0] / Xc[:, 2] + K[0, 2]
    v = K[1, 1] * Xc[:, 1] / Xc[:, 2] + K[1, 2]
    ui, vi = np.rint(u).astype(int), np.rint(v).astype(int)
    inside = (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    depth = np.full(h * w, np.inf, np.float32)
    np.minimum.at(depth, vi[inside] * w + ui[inside], Xc[inside, 2].astype(np.float32))
    depth[~np.isfinite(depth)] = np.nan
    return depth.reshape(h, w)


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
    cache: dict[int, np.ndarray] = {}

    def image(k):
        if k not in cache:
            img = cv2.imread(str(Path(image_dir) / rec.images[k].name), cv2.IMREAD_COLOR)
            if img is None:
                raise InputError(f"cannot read image {Path(image_dir) / rec.images[k].name}")
            if undistort is not None:
                img = undistort(img)
            if scale != 1.0:
                h, w = img.shape[:2]
                img = cv2.resize(img, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
            cache[k] = img
            if len(cache) > 8:
                cache.pop(next(iter(cache)))
        return cache[k]

    fusion = VoxelFusion(fusion_voxel(cfg, gsd_m, long_side))
    for n, i in enumerate(refs):
        ref = image(i)
        maps = np.stack([_depth_from_pair(rec, i, j, ref, image(j), Kcv, cfg, points[i]) for j in pairs[i]])  # (k, h, w)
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
        return DenseResult("no dense points", 0, len(refs), time.perf_counter() - t0)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pc.colors = o3d.utility.Vector3dVector(colours)
    o3d.io.write_point_cloud(str(out_path), pc)
    dt = time.perf_counter() - t0
    log.info("dense: %d points from %d reference images of %d (scale %g) in %.1f s", len(pc.points), len(refs),
             len(pairs), scale, dt)
    return DenseResult("ok", len(pc.points), len(refs), dt, str(out_path))
