"""The lens of the simulated photographs: Brown-Conrady distortion (OpenCV's k1, k2, p1, p2, k3), a calibrated
focal length and a principal point that are not the nominal ones.

The renderer is a pinhole; `none` keeps it (an idealisation: the planner's camera, exact, no distortion).
A real lens is simulated by rendering a pinhole image of the true focal length on a canvas large enough for
the undistorted extent of the frame and resampling it (bilinear) at the distorted position of every pixel:
for each output pixel, its undistorted normalised ray comes from OpenCV's iterative undistortPoints, and the
map is computed once per camera. The photograph then has the true intrinsics, which the SfM stage is not
told (it self-calibrates from the nominal camera, as a user starts from the EXIF focal length).

`p4rtk_2018`: one Phantom 4 RTK unit's factory calibration as its photographs carry it (XMP DewarpData,
published with a 2018 image, 3:2 mode 5472 x 3648 px): fx 3659.78, fy 3653.17 px, principal point
(-7.71, +45.90) px from the image centre, k1 -0.269478, k2 0.115681, p1 -0.0000875619, p2 -0.000306177,
k3 -0.0357628. The design focal length is 8.8 mm on 2.41 um pixels (3651.5 px). The coefficients act on
normalised coordinates, so they hold at any resolution of the same sensor and lens (the `_sim` presets, the
4:3 mode); the focal ratio and the principal point's offset (as a fraction of the 5472 x 3648 frame's
height, the dimension both modes share) scale with the image. One unit, not a model mean: another
unit's values differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sgpg.errors import InputError
from sgpg.geometry.camera import Camera


@dataclass(frozen=True)
class Lens:
    name: str
    k: tuple[float, float, float, float, float]      # k1, k2, p1, p2, k3 (OpenCV order)
    focal_ratio: tuple[float, float]                 # calibrated fx, fy over the nominal focal length
    offset: tuple[float, float]                      # principal point from the centre, in units of image height

    def true_camera(self, nominal: Camera) -> Camera:
        """The camera the photographs are taken with: the nominal one with this unit's focal and centre."""
        return Camera(nominal.width, nominal.height, nominal.fx * self.focal_ratio[0], nominal.fy * self.focal_ratio[1],
                      nominal.cx + self.offset[0] * nominal.height, nominal.cy + self.offset[1] * nominal.height,
                      f"{nominal.name}+{self.name}")

    def to_dict(self, nominal: Camera) -> dict:
        cam = self.true_camera(nominal)
        return {"lens": self.name, "model": "OPENCV5 (k1, k2, p1, p2, k3)", "fx": cam.fx, "fy": cam.fy, "cx": cam.cx,
                "cy": cam.cy, "k": list(self.k), "width": cam.width, "height": cam.height}


DESIGN_FOCAL_PX = 8.8 / 2.41e-3
LENSES: dict[str, Lens | None] = {
    "none": None,
    "p4rtk_2018": Lens("p4rtk_2018", (-0.269478, 0.115681, -0.0000875619, -0.000306177, -0.0357628),
                       (3659.78 / DESIGN_FOCAL_PX, 3653.17 / DESIGN_FOCAL_PX), (-7.71 / 3648, 45.90 / 3648)),
}


def get_lens(name: str) -> Lens | None:
    try:
        return LENSES[name]
    except KeyError:
        raise InputError(f"unknown lens {name!r}; choose one of {', '.join(LENSES)}") from None


CHUNK = 1 << 19          # points per OpenCV call: projectPoints returns a 15-column Jacobian per point (240 B);
                         # a whole 4864 x 3648 frame at once took 10 GB


def undistorted_rays(cam: Camera, k, uv: np.ndarray) -> np.ndarray:
    """(n, 2) normalised undistorted coordinates of COLMAP-convention pixels uv (n, 2) of a distorting camera."""
    import cv2

    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    uv = np.asarray(uv, np.float64)
    out = np.empty((len(uv), 2))
    for a in range(0, len(uv), CHUNK):
        pts = (uv[a:a + CHUNK] - 0.5).reshape(-1, 1, 2)
        out[a:a + CHUNK] = cv2.undistortPoints(pts, cam.K_opencv, np.asarray(k, float), R=np.eye(3), P=np.eye(3),
                                               criteria=crit).reshape(-1, 2)
    return out


def distort(cam: Camera, k, xy: np.ndarray) -> np.ndarray:
    """(n, 2) COLMAP-convention pixels of normalised undistorted coordinates xy (n, 2)."""
    import cv2

    xy = np.asarray(xy, float)
    out = np.empty((len(xy), 2))
    for a in range(0, len(xy), CHUNK):
        pts = np.c_[xy[a:a + CHUNK], np.ones(len(xy[a:a + CHUNK]))].reshape(-1, 1, 3)
        uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K_opencv, np.asarray(k, float))
        out[a:a + CHUNK] = uv.reshape(-1, 2) + 0.5
    return out


FOLD_CHECK = 64          # the border is sampled this finely to refuse a distortion that folds the image


@lru_cache(maxsize=4)
def distortion_maps(nominal: Camera, lens: Lens) -> tuple[np.ndarray, np.ndarray, Camera]:
    """(map_x, map_y) float32 (h, w) into a pinhole render, and that render's camera (same focal, larger canvas)."""
    cam = lens.true_camera(nominal)
    _check_monotone(cam, lens)
    w, h = cam.width, cam.height
    mx, my = np.empty((h, w), np.float32), np.empty((h, w), np.float32)
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    rows = max(1, CHUNK // w)                       # a block of rows at a time: the frame's float64 rays never
    for a in range(0, h, rows):                     # exist at once (8192 x 5460 would take 3 GB)
        u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(a, min(h, a + rows)) + 0.5)
        uv = np.c_[u.ravel(), v.ravel()]
        xy = undistorted_rays(cam, lens.k, uv)
        err = float(np.abs(distort(cam, lens.k, xy) - uv).max())
        if not np.isfinite(err) or err > 0.01:
            raise InputError(f"lens {lens.name}: its distortion cannot be inverted over the frame ({err:.3g} px off)")
        lo, hi = np.minimum(lo, xy.min(axis=0)), np.maximum(hi, xy.max(axis=0))
        mx[a:a + rows] = (xy[:, 0] * cam.fx).reshape(u.shape)
        my[a:a + rows] = (xy[:, 1] * cam.fy).reshape(u.shape)
    pad = 2.0
    rw = int(np.ceil((hi[0] - lo[0]) * cam.fx + 2 * pad))
    rh = int(np.ceil((hi[1] - lo[1]) * cam.fy + 2 * pad))
    render_cam = Camera(rw, rh, cam.fx, cam.fy, pad - lo[0] * cam.fx, pad - lo[1] * cam.fy, f"{cam.name} canvas")
    mx += np.float32(render_cam.cx - 0.5)
    my += np.float32(render_cam.cy - 0.5)
    return mx, my, render_cam


def _check_monotone(cam: Camera, lens: Lens) -> None:
    """Refuse a distortion whose radial map turns back before it reaches the frame's corners (pixels that would
    see two directions)."""
    r_frame = float(np.hypot(max(cam.cx, cam.width - cam.cx) / cam.fx, max(cam.cy, cam.height - cam.cy) / cam.fy))
    r = np.linspace(0.0, 4.0 * r_frame, FOLD_CHECK * 64)
    k1, k2, _, _, k3 = lens.k
    rd = r * (1 + k1 * r ** 2 + k2 * r ** 4 + k3 * r ** 6)
    reach = np.flatnonzero(rd >= r_frame)
    end = int(reach[0]) if len(reach) else len(r) - 1
    if not len(reach) or (np.diff(rd[:end + 1]) <= 0).any():
        raise InputError(f"lens {lens.name}: its radial distortion folds the image before the frame's corners")


def apply(image: np.ndarray, maps, interpolation: str = "linear") -> np.ndarray:
    """The distorted photograph from a render on the maps' canvas."""
    import cv2

    mode = cv2.INTER_LINEAR if interpolation == "linear" else cv2.INTER_NEAREST
    return cv2.remap(image, maps[0], maps[1], mode, borderMode=cv2.BORDER_REPLICATE)
