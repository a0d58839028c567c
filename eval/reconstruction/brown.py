"""The five-term Brown-Conrady lens (k1, k2, p1, p2, k3) on a self-calibrated model, which COLMAP cannot adjust.

COLMAP's OPENCV model has no k3, and its FULL_OPENCV frees k3 with the rational k4-k6, which a bundle adjustment
cannot hold at zero (all distortion terms are refined or none; freed, they trade against each other: on zhlp's
box plan at 56-56 k1 went to -2.6 and k4 to -2.3). The five-term model is what photogrammetry suites fit and what
a P4RTK's factory calibration carries; OPENCV's best fit to that lens is 1.37 px RMS off over the real frame
(13.7 px in the corners, bench/results/lens_fit.json), and zhlp's OPENCV self-calibrations were 4-7 px RMS off
(60 px in the corners: the corners' tie points, far off under the nominal camera, were dropped by the first
mapping).

`with_k3` alternates two steps on a copy of the model: the camera's nine terms fitted to the model's observations
with poses and points held (scipy least squares, Huber at 1 px: a problem of nine unknowns), then a bundle
adjustment of poses and points with the reported positions as priors and the camera held, as FULL_OPENCV with
k4-k6 at 0 (the five-term model exactly). It stops when the camera moves no pixel of the frame by more than
`TOL_PX`, or after `MAX_ROUNDS`. On the 56-56 model: 5.1 px RMS (60 max) from the true lens, 3.0 after one round,
1.2 (8.2 max) after 14.
"""

from __future__ import annotations

import logging
from contextlib import nullcontext

import numpy as np

from eval.reconstruction.adjust import adjust_with_priors

log = logging.getLogger(__name__)

MAX_ROUNDS = 20
TOL_PX = 0.05
GRID = (33, 25)            # the frame's pixels the camera's change is measured on (as calibration_error's)


def project(q: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """COLMAP-convention pixels of normalised camera coordinates xy (n, 2) through q = fx, fy, cx, cy, k1, k2,
    p1, p2, k3 (OpenCV's distortion model)."""
    fx, fy, cx, cy, k1, k2, p1, p2, k3 = q
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.c_[fx * xd + cx, fy * yd + cy]


def observations(rec) -> tuple[np.ndarray, np.ndarray]:
    """(xy, uv): every observation of a triangulated point in the model, its point in its camera's normalised
    coordinates and the pixel it was observed at."""
    xs, uvs = [], []
    for image_id in rec.reg_image_ids():
        image = rec.images[image_id]
        P = image.cam_from_world().matrix()
        pts = [(rec.points3D[p.point3D_id].xyz, p.xy) for p in image.points2D if p.has_point3D()]
        if not pts:
            continue
        X = np.array([a for a, _ in pts]) @ P[:, :3].T + P[:, 3]
        xs.append(X[:, :2] / X[:, 2:])
        uvs.append(np.array([b for _, b in pts]))
    return (np.concatenate(xs), np.concatenate(uvs)) if xs else (np.zeros((0, 2)), np.zeros((0, 2)))


def fit_camera(q: np.ndarray, xy: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """The nine camera terms that best project xy onto uv, from q."""
    from scipy.optimize import least_squares

    return least_squares(lambda p: (project(p, xy) - uv).ravel(), q, loss="huber", f_scale=1.0).x


def frame_shift_px(width: int, height: int, a: np.ndarray, b: np.ndarray) -> float:
    """How far camera b puts the frame's pixels' rays (through camera a) from where a does: max over the grid."""
    from sgpg.geometry.camera import Camera
    from sim.lens import undistorted_rays

    u, v = np.meshgrid(np.linspace(0.5, width - 0.5, GRID[0]), np.linspace(0.5, height - 0.5, GRID[1]))
    uv = np.c_[u.ravel(), v.ravel()]
    rays = undistorted_rays(Camera(width, height, *a[:4]), [*a[4:8], a[8]], uv)
    return float(np.abs(project(b, rays) - uv).max())


def folds(width: int, height: int, q: np.ndarray) -> bool:
    """Whether the radial map turns back before the frame's corners (two directions onto one pixel)."""
    k1, k2, k3 = q[4], q[5], q[8]
    r_max = float(np.hypot(max(q[2], width - q[2]) / q[0], max(q[3], height - q[3]) / q[1])) * 1.5
    r = np.linspace(0.0, r_max, 2048)
    rd = r * (1.0 + k1 * r ** 2 + k2 * r ** 4 + k3 * r ** 6)
    return bool((np.diff(rd) <= 0).any())


def with_k3(rec, pose_priors, quiet=nullcontext, threads: int = 1, seed: int = 0):
    """A copy of the self-calibrated model `rec` (one OPENCV camera) with its camera as the five-term lens
    (FULL_OPENCV, k4-k6 at 0) and poses and points adjusted to it; `rec` itself when the lens folds the frame
    or the model has no observations. quiet(): the context COLMAP's adjustments run in (its log's redirection);
    threads and seed: theirs (eval.reconstruction.adjust)."""
    import pycolmap

    cid, cam = next(iter(rec.cameras.items()))
    p = np.asarray(cam.params, float)
    q = np.r_[p[:8], 0.0]
    out = pycolmap.Reconstruction(rec)
    xy, uv = observations(out)
    if len(xy) < 100:
        log.warning("five-term lens: %d observations, the camera is kept", len(xy))
        return rec
    for rounds in range(1, MAX_ROUNDS + 1):
        new = fit_camera(q, xy, uv)
        if folds(cam.width, cam.height, new):
            log.warning("five-term lens: the fit folds the frame (k1 %.3f, k2 %.3f, k3 %.3f); the camera is kept",
                        new[4], new[5], new[8])
            return rec
        moved, q = frame_shift_px(cam.width, cam.height, q, new), new
        out.cameras[cid] = pycolmap.Camera(model="FULL_OPENCV", width=cam.width, height=cam.height,
                                           params=[*q[:8], q[8], 0.0, 0.0, 0.0], camera_id=cid)
        adjust_with_priors(out, pose_priors, quiet=quiet, threads=threads, seed=seed)
        if moved < TOL_PX:
            break
        xy, uv = observations(out)
    log.info("five-term lens after %d rounds: k1 %.4f, k2 %.4f, k3 %.4f (last move %.3f px)", rounds, q[4], q[5],
             q[8], moved)
    return out
