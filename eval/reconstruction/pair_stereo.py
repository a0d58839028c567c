"""Depth of a reference image from one stereo pair: rectification, disparity passes, back-projection.

Rectification is computed here rather than by cv2.stereoRectify. stereoRectify with alpha=1 fits both whole
images in one frame, shrinking the focal length when the baseline leaves the image plane or the images turn:
on the real P4RTK at 53% overlap its median focal length was 0.61 of the images' (13 of 98 pairs under a third,
dropped), so stereo ran at a third of the pixels. Here both cameras turn to the frame whose x axis is the
baseline (Fusiello, Trucco and Verri 2000) at the images' own focal length, and the canvas is only the part of
the reference that the neighbour can match: the rows both images span, the columns whose disparities the pair's
sparse points allow. The reference is always the left image (the baseline runs to the neighbour), so nothing
is flipped or transposed.

SGBM searches the disparities the pair's sparse points span (up to `max_disparities`, beyond which the near end
is cut) with the neighbour shifted by the first of them and both canvases padded on the left by the search's
width, so that SGBM's band of unmatched columns falls on the padding and not on the canvas. One search, not
several narrower ones: where narrower passes overlapped, a pixel outside one pass took a wrong but valid
disparity in it, and half of a synthetic ground plane was lost to the clashes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SGBM_MODES = {"sgbm": cv2.STEREO_SGBM_MODE_SGBM, "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY, "hh": cv2.STEREO_SGBM_MODE_HH}

MAX_CANVAS = 2.0
"""largest canvas, in image areas: beyond it the rectified focal length is reduced to fit."""


def _sixteens(span: float) -> int:
    """A disparity count SGBM takes: span rounded up to a multiple of 16, at least 16."""
    return max(16, int(np.ceil(span / 16.0)) * 16)


@dataclass(frozen=True)
class Rectified:
    """A pair's rectified frame: R_i, R_j turn camera i's and j's coordinates into it; f its focal length,
    px; baseline its length in the model's units; x0, y0 the rectified coordinates (principal point at 0) of the
    canvas's first column and row, width and height its size."""
    R_i: np.ndarray
    R_j: np.ndarray
    f: float
    baseline: float
    x0: float
    y0: float
    width: int
    height: int


def rectifying_rotation(P_i: np.ndarray, P_j: np.ndarray) -> tuple[np.ndarray, float] | None:
    """World-to-rectified rotation (rows: the baseline, the reference's axis made orthogonal) and the baseline
    length of the cam_from_world poses (3, 4); None when the baseline runs along the reference's optical axis."""
    b = _centre(P_j) - _centre(P_i)
    length = float(np.linalg.norm(b))
    if length < 1e-9:
        return None
    x = b / length
    y = np.cross(P_i[2, :3], x)
    if np.linalg.norm(y) < 0.2:                    # within 12 deg of the optical axis: no stereo
        return None
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)]), length


def _border(K: np.ndarray, w: int, h: int, n: int = 16) -> np.ndarray:
    """(4n, 3) rays through the image's border pixels (OpenCV convention K)."""
    t = np.linspace(0.0, 1.0, n)
    u = np.concatenate([t * (w - 1), np.full(n, w - 1.0), t * (w - 1), np.zeros(n)])
    v = np.concatenate([np.zeros(n), t * (h - 1), np.full(n, h - 1.0), t * (h - 1)])
    return np.stack([u, v, np.ones_like(u)], 1) @ np.linalg.inv(K).T


def _extent(R: np.ndarray, K: np.ndarray, w: int, h: int) -> np.ndarray | None:
    """(xmin, xmax, ymin, ymax) of the image's border in the rectified frame at unit focal length; None when
    part of the image turns behind the rectified camera."""
    r = _border(K, w, h) @ R.T
    if (r[:, 2] < 0.1 * np.linalg.norm(r, axis=1)).any():
        return None
    q = r[:, :2] / r[:, 2:]
    return np.array([q[:, 0].min(), q[:, 0].max(), q[:, 1].min(), q[:, 1].max()])


def rectify(rot: tuple[np.ndarray, float], P_i: np.ndarray, P_j: np.ndarray, K: np.ndarray, w: int, h: int,
            z_near: float, z_far: float) -> tuple[Rectified, float, float] | None:
    """The pair's rectified frame and canvas from its rectifying_rotation, and the disparity range [dmin, dmax]
    of depths z_near..z_far (in the rectified frame); None when part of an image turns behind the rectified
    camera or the neighbour sees none of the canvas."""
    Rn, length = rot
    R_i, R_j = Rn @ P_i[:, :3].T, Rn @ P_j[:, :3].T
    a, b = _extent(R_i, K, w, h), _extent(R_j, K, w, h)
    if a is None or b is None:
        return None
    f = 0.5 * (K[0, 0] + K[1, 1])
    dmin, dmax = f * length / z_far, f * length / z_near
    for _ in range(2):                             # at most once more, at the reduced focal length
        x0, x1 = max(a[0] * f, b[0] * f + dmin), min(a[1] * f, b[1] * f + dmax)
        y0, y1 = max(a[2], b[2]) * f, min(a[3], b[3]) * f
        if x1 - x0 < 16 or y1 - y0 < 16:
            return None
        area = (x1 - x0) * (y1 - y0) / (w * h)
        if area <= MAX_CANVAS:
            break
        scale = np.sqrt(MAX_CANVAS / area)
        f, dmin, dmax = f * scale, dmin * scale, dmax * scale
    # the canvas's pixel centres on the reference's when the pair is not turned (a half-pixel offset would land
    # two canvas pixels on one image pixel and none on the next)
    cx, cy = np.floor(x0 + K[0, 2]) - K[0, 2], np.floor(y0 + K[1, 2]) - K[1, 2]
    rect = Rectified(R_i, R_j, f, length, float(cx), float(cy), int(np.ceil(x1 - cx)), int(np.ceil(y1 - cy)))
    return rect, dmin, dmax


def _remap(img: np.ndarray, K: np.ndarray, R: np.ndarray, f: float, x0: float, y0: float, size) -> np.ndarray:
    """The image on the rectified canvas whose first column and row are at rectified x0, y0 (size (w, h))."""
    P = np.array([[f, 0.0, -x0], [0.0, f, -y0], [0.0, 0.0, 1.0]])
    m1, m2 = cv2.initUndistortRectifyMap(K, None, R, P, size, cv2.CV_32FC1)
    return cv2.remap(img, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def _sgbm(n: int, cfg):
    return cv2.StereoSGBM_create(minDisparity=0, numDisparities=n, blockSize=cfg.block, P1=8 * cfg.block ** 2,
                                 P2=32 * cfg.block ** 2, disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100,
                                 speckleRange=2, mode=SGBM_MODES[cfg.sgbm_mode])


def disparity(left: np.ndarray, right: np.ndarray, lo: int, n: int, cfg) -> np.ndarray:
    """Disparity (NaN where unknown) of the canvas left[:, n:] over lo..lo + n: `left` carries n columns of the
    reference before the canvas, `right` is the neighbour's canvas shifted by lo, as wide as `left`."""
    d = _sgbm(n, cfg).compute(left, right)[:, n:].astype(np.float32) / 16.0
    return np.where(d > 0, d + lo, np.nan).astype(np.float32)


def pair_depth(P_i: np.ndarray, P_j: np.ndarray, gray_i: np.ndarray, gray_j: np.ndarray, K: np.ndarray, cfg,
               X: np.ndarray) -> np.ndarray:
    """Depth map (h, w) in reference camera i (cam_from_world P_i) from the pair with camera j; NaN where unknown.
    gray_*: the grey images; K in OpenCV's pixel convention (both cameras); X (n, 3): the sparse points the
    reference sees (its disparity range). Pixel (u, v) of the result is at index [v, u]."""
    h, w = gray_i.shape
    blank = np.full((h, w), np.nan, np.float32)
    rot = rectifying_rotation(P_i, P_j)
    if rot is None or len(X) < 20:
        return blank
    z = (X - _centre(P_i)) @ rot[0][2]            # depth along the rectified axis
    z = z[z > 0]
    if len(z) < 20:
        return blank
    m = cfg.span_margin
    got = rectify(rot, P_i, P_j, K, w, h, np.percentile(z, 1) / (1 + m), np.percentile(z, 99) / (1 - m))
    if got is None:
        return blank
    rect, dmin, dmax = got
    lo = int(np.floor(dmin))
    n = min(_sixteens(dmax - lo), cfg.max_disparities)
    size = (rect.width + n, rect.height)
    left = _remap(gray_i, K, rect.R_i, rect.f, rect.x0 - n, rect.y0, size)
    right = _remap(gray_j, K, rect.R_j, rect.f, rect.x0 - n - lo, rect.y0, size)
    disp = disparity(left, right, lo, n, cfg)
    canvas = left[:, n:].astype(np.float32)
    mean = cv2.blur(canvas, (7, 7))
    sd = np.sqrt(np.maximum(cv2.blur(canvas ** 2, (7, 7)) - mean ** 2, 0))
    valid = np.isfinite(disp) & (disp > 0) & (sd >= cfg.min_texture) & (canvas > 0)
    return _back_project(rect, disp, valid, K, w, h)


def _centre(P: np.ndarray) -> np.ndarray:
    return -P[:, :3].T @ P[:, 3]


def _back_project(rect: Rectified, disp: np.ndarray, valid: np.ndarray, K: np.ndarray, w: int, h: int) -> np.ndarray:
    """The canvas's depths as a depth map of the reference camera (the nearest where two land on one pixel)."""
    rows, cols = np.nonzero(valid)
    zr = rect.f * rect.baseline / disp[rows, cols]
    Xr = np.stack([(cols + rect.x0) / rect.f * zr, (rows + rect.y0) / rect.f * zr, zr], axis=1)
    Xc = Xr @ rect.R_i                             # R_i turns camera coordinates into rectified ones
    Xc = Xc[Xc[:, 2] > 0]
    u = np.rint(K[0, 0] * Xc[:, 0] / Xc[:, 2] + K[0, 2]).astype(int)
    v = np.rint(K[1, 1] * Xc[:, 1] / Xc[:, 2] + K[1, 2]).astype(int)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    depth = np.full(h * w, np.inf, np.float32)
    np.minimum.at(depth, v[inside] * w + u[inside], Xc[inside, 2].astype(np.float32))
    depth[~np.isfinite(depth)] = np.nan
    return depth.reshape(h, w)
