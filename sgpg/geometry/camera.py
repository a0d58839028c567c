"""Pinhole camera models, GSD <-> distance, fields of view, footprints and presets.

Conventions (docs/ARCHITECTURE.md, "Frames and units"): intrinsics in pixels in the COLMAP convention (pixel centres at +0.5, so the
principal point of a centred camera is (width/2, height/2)); axes x right, y down, z forward.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from sgpg.errors import InputError


def _positive(name: str, value: float) -> float:
    if not isinstance(value, (int, float, np.integer, np.floating)) or not math.isfinite(value) or value <= 0:
        raise InputError(f"camera {name} must be a positive finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera. Lengths in pixels; `gsd` and distances in metres."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    name: str = "custom"

    def __post_init__(self) -> None:
        for key in ("width", "height"):
            value = getattr(self, key)
            if int(value) != value or value <= 0:
                raise InputError(f"camera {key} must be a positive integer number of pixels, got {value!r}")
            object.__setattr__(self, key, int(value))
        for key in ("fx", "fy"):
            object.__setattr__(self, key, _positive(f"focal length {key} (px)", getattr(self, key)))
        for key, limit in (("cx", self.width), ("cy", self.height)):
            value = getattr(self, key)
            if not math.isfinite(value) or not 0 <= value <= limit:
                raise InputError(f"camera principal point {key}={value!r} lies outside the image (0..{limit})")
            object.__setattr__(self, key, float(value))

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_sensor(cls, width: int, height: int, focal_mm: float, pixel_um: float, name: str = "custom") -> "Camera":
        """A centred camera from its sensor: image size in px, focal length in mm, pixel pitch in um."""
        focal_mm = _positive("focal length (mm)", focal_mm)
        pixel_um = _positive("pixel size (um)", pixel_um)
        _positive("width (px)", width)
        _positive("height (px)", height)
        f_px = focal_mm * 1000.0 / pixel_um
        return cls(int(width), int(height), f_px, f_px, width / 2.0, height / 2.0, name)

    @classmethod
    def from_dict(cls, data: dict) -> "Camera":
        try:
            return cls(data["width"], data["height"], data["fx"], data["fy"], data["cx"], data["cy"],
                       data.get("name", "custom"))
        except KeyError as exc:
            raise InputError(f"camera description lacks {exc.args[0]!r} (needs width, height, fx, fy, cx, cy)") from None

    def to_dict(self) -> dict:
        return asdict(self)

    # -- geometry -----------------------------------------------------------------------------
    @property
    def focal_px(self) -> float:
        """Focal length in pixels along x (the one the paper's d_m = f GSD uses)."""
        return self.fx

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def K_opencv(self) -> np.ndarray:
        """K in OpenCV's pixel convention (pixel centres at integers; ours, COLMAP's, at +0.5)."""
        return opencv_K(self.K)

    @property
    def hfov(self) -> float:
        """Horizontal field of view in radians."""
        return 2.0 * math.atan(self.width / (2.0 * self.fx))

    @property
    def vfov(self) -> float:
        """Vertical field of view in radians."""
        return 2.0 * math.atan(self.height / (2.0 * self.fy))

    def gsd_at(self, distance_m: float) -> float:
        """Ground sample distance (m/px) at a fronto-parallel distance."""
        return _positive("distance (m)", distance_m) / self.fx

    def distance_for_gsd(self, gsd_m: float) -> float:
        """Shooting distance (m) that gives `gsd_m` metres per pixel (d_m = f * GSD)."""
        return _positive("GSD (m/px)", gsd_m) * self.fx

    def footprint(self, distance_m: float) -> tuple[float, float]:
        """(width, height) in metres of the area seen fronto-parallel at `distance_m`."""
        d = _positive("distance (m)", distance_m)
        return self.width * d / self.fx, self.height * d / self.fy

    def spacing(self, gsd_m: float, forward: float, side: float) -> tuple[float, float]:
        """(forward, side) spacing in metres between neighbouring images at this GSD that overlap by forward
        and side (shares of the image width and height): the one rule of targets, grids and size limits."""
        return (1 - forward) * self.width * gsd_m, (1 - side) * self.height * gsd_m

    def spacing_at(self, distance_m: float, forward: float, side: float) -> tuple[float, float]:
        """The same spacing for images shot fronto-parallel from distance_m (a grid's altitude)."""
        fw, fh = self.footprint(distance_m)
        return (1 - forward) * fw, (1 - side) * fh

    def scaled(self, k: float, name: str | None = None) -> "Camera":
        """The same camera at `k` times the resolution; the field of view is kept exactly.

        The pixel counts are rounded, and the focal lengths follow the rounded size so that
        width / fx (and hence the FOV) stays what it was.
        """
        k = _positive("scale factor", k)
        w = max(1, round(self.width * k))
        h = max(1, round(self.height * k))
        sx, sy = w / self.width, h / self.height
        return replace(self, width=w, height=h, fx=self.fx * sx, fy=self.fy * sy,
                       cx=self.cx * sx, cy=self.cy * sy, name=name or f"{self.name}@{w}x{h}")

    def scaled_to_width(self, width: int, name: str | None = None) -> "Camera":
        return self.scaled(width / self.width, name)


# Presets. The simulation variants keep the FOV at about 1000 px wide so that rendering and SfM fit
# the CPU budget; the pixel pitch of a scaled camera grows accordingly (GSD is set by distance).
_SENSORS = {
    # name: (width px, height px, focal mm, pixel um, simulation scale)
    "p4rtk": (4864, 3648, 8.8, 2.4, 1024 / 4864),          # DJI Phantom 4 RTK, 4:3 mode (paper 3.2.3)
    "p4rtk_field": (5472, 3648, 8.8, 2.4, 0.1875),         # P4RTK 3:2 mode used in the field test (4.4)
    "smith2018": (6000, 4000, 14.16, 3.9, 0.17),           # the camera of [20] (Smith et al. 2018)
    "urbanscene": (6000, 4000, 20.30, 3.9, 0.17),          # the camera of [30,31] (UrbanScene3D)
    "m300_p1_35": (8192, 5460, 35.0, 4.4, 0.125),          # DJI M300 RTK + Zenmuse P1, 35 mm lens
}


def _build_presets() -> dict[str, Camera]:
    presets: dict[str, Camera] = {}
    for name, (w, h, f_mm, p_um, k) in _SENSORS.items():
        cam = Camera.from_sensor(w, h, f_mm, p_um, name)
        presets[name] = cam
        presets[f"{name}_sim"] = cam.scaled(k, f"{name}_sim")
    return presets


PRESETS: dict[str, Camera] = _build_presets()
DEFAULT_CAMERA = "p4rtk_sim"


def get_camera(name: str) -> Camera:
    """A preset camera by name; raises with the list of presets when unknown."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(f"unknown camera preset {name!r}; choose one of: {', '.join(sorted(PRESETS))}") from None


def opencv_K(K: np.ndarray) -> np.ndarray:
    """COLMAP intrinsics (pixel centres at +0.5) in OpenCV's convention (pixel centres at integers)."""
    Kc = np.array(K, float)
    Kc[0, 2] -= 0.5
    Kc[1, 2] -= 0.5
    return Kc
