"""The camera SfM solves for, and how far it is from the lens the photographs were taken with.

`sfm.camera_model` PINHOLE holds the plan's camera fixed (an idealisation that holds only when the
photographs have exactly those intrinsics: the simulator's `--lens none`). OPENCV (k1, k2, p1, p2) starts
from the plan's nominal camera, the one a user has from the EXIF focal length, with no distortion, in two
passes (eval.reconstruction.sfm.self_calibrate): the images are mapped with that camera held fixed, one
bundle adjustment of a copy of that model, the reported positions as priors (they fix the scale, which a
free adjustment trades against the focal length), gives the lens, the matches are verified again under it,
the images are mapped again with that lens held fixed, and one more such adjustment of the second model gives
the lens kept. The lens is never refined while a block grows: from the first image pair on, with zero
distortion, that failed one mini replicate in five at 3 of 62 images, and from the adjusted lens it collapsed
the focal length on zhlp at 60-60 (3,680 to 285 px; 4 of 91 images registered, 82 with the lens held).
Dense stereo then works on images undistorted to the refined pinhole. FACTORY holds the lens the photographs
carry fixed from the start (a P4RTK writes its factory calibration into every photograph's XMP DewarpData; the
simulator's is its true lens, which a real factory calibration only approximates), in COLMAP's FULL_OPENCV with
k4-k6 at 0: OPENCV has no k3, and its best fit to the P4RTK lens is 1.4 px RMS off (13.7 px in the corners).
FACTORY_REFINED starts from that factory lens, maps with it held, then adjusts its focal length and principal
point on the whole model with the reported positions as priors, its distortion held (what drifts in a unit is
focus and temperature; the five-term alternation of BROWN, tried from the factory start, left a lens 0.3% and
14 px off where it was: 15.3 px RMS before, 15.2 after, on zhlp's 53-53 flight).
Both are told the factory calibration: the true lens with `sfm.factory_error` added (focal length %, principal
point px); unset, the factory values are the lens in flight exactly (an idealisation: a unit's factory
calibration drifts with temperature, focus and knocks, by an amount no published figure here states).

The calibration error compares the refined camera with the true lens (flight/summary.json "lens"): every
pixel of a 33 x 25 grid is turned into its ray by the true lens and projected back by the refined camera;
the displacement's RMS and maximum (px) say how wrong the model is, where it matters, in pixels. Part of it
a camera's attitude absorbs: a principal point moved by 10 px is the camera turned by 10 px's angle, which the
poses take up without harm to the model (zhlp's 53-53 flight with its factory lens 0.3% and 14 px off, 15.3 px
RMS: F 63.6% against 63.9% with the exact lens). `unrotated_rms_px` and `_max_px` are the displacement left after
the one rotation of the rays that best removes it, the part of the error no pose can take up.
"""

from __future__ import annotations

import numpy as np

EXTRA = {"PINHOLE": 0, "OPENCV": 4, "FULL_OPENCV": 8}    # distortion parameters after fx, fy, cx, cy


def initial_params(camera, model: str) -> str:
    """COLMAP camera parameters of the nominal camera in `model`, with no distortion."""
    return ",".join(str(v) for v in [camera.fx, camera.fy, camera.cx, camera.cy] + [0.0] * EXTRA[model])


FROM_FACTORY = ("FACTORY", "FACTORY_REFINED")   # the models that start from the lens the photographs carry


def factory_lens(lens: dict, error: tuple[float, float, float] | None) -> dict:
    """The factory calibration the photographs carry: the lens in flight (sim.lens.Lens.to_dict) with `error`
    (focal length %, principal point x and y px) added; the lens itself when error is None."""
    if error is None:
        return lens
    scale = 1.0 + error[0] / 100.0
    return lens | {"fx": lens["fx"] * scale, "fy": lens["fy"] * scale, "cx": lens["cx"] + error[1],
                   "cy": lens["cy"] + error[2]}


def camera_label(sfm: dict) -> str | None:
    """The SfM camera of a run's recorded sfm settings, with the factory calibration's stated error when it has one:
    'FACTORY_REFINED (factory +0.3%, +10, -10 px)'."""
    model, error = sfm.get("camera_model"), sfm.get("factory_error")
    if model not in FROM_FACTORY or not error:
        return model
    return f"{model} (factory {error[0]:+g}%, {error[1]:+g}, {error[2]:+g} px)"


def initial_camera(camera, model: str, lens: dict | None = None,
                   error: tuple[float, float, float] | None = None) -> tuple[str, str]:
    """The COLMAP camera model and parameters SfM starts from: the nominal camera without distortion (BROWN as
    OPENCV: its k3 comes after the self-calibration), or for FACTORY and FACTORY_REFINED the factory calibration
    (factory_lens of the lens the photographs carry, fx, fy, cx, cy, k1, k2, p1, p2, k3 in COLMAP's pixel
    convention, and `error`) as FULL_OPENCV with k4-k6 at 0, the nominal pinhole when there is no lens."""
    if model == "BROWN":                          # self-calibrated as OPENCV first
        return "OPENCV", initial_params(camera, "OPENCV")
    if model not in FROM_FACTORY:
        return model, initial_params(camera, model)
    if lens is None:
        return "PINHOLE", initial_params(camera, "PINHOLE")
    lens = factory_lens(lens, error)
    k = list(lens["k"]) + [0.0] * (5 - len(lens["k"]))
    return "FULL_OPENCV", ",".join(str(float(v)) for v in [lens["fx"], lens["fy"], lens["cx"], lens["cy"], *k, 0, 0, 0])


def estimated(rec) -> dict:
    """The model's (single) camera: {model, fx, fy, cx, cy, k} (COLMAP's pixel convention, OpenCV's k order)."""
    cam = next(iter(rec.cameras.values()))
    p = np.asarray(cam.params, float)
    model = cam.model.name if hasattr(cam.model, "name") else str(cam.model).split(".")[-1]
    if model == "SIMPLE_PINHOLE":
        p = np.r_[p[0], p]
    return {"model": model, "fx": float(p[0]), "fy": float(p[1]), "cx": float(p[2]), "cy": float(p[3]),
            "k": [float(v) for v in p[4:]], "width": int(cam.width), "height": int(cam.height)}


def camera_of(c: dict):
    """The pinhole part of a camera dict (estimated() or a lens's to_dict()) as a Camera."""
    from sgpg.geometry.camera import Camera

    return Camera(c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"], c.get("model", "camera"))


def undistorter(est: dict):
    """image -> the image undistorted to the refined pinhole (same size and intrinsics), or None for a pinhole."""
    import cv2

    if not any(est["k"]):
        return None
    size, K = (est["width"], est["height"]), camera_of(est).K_opencv
    mx, my = cv2.initUndistortRectifyMap(K, np.asarray(est["k"], float), None, K, size, cv2.CV_32FC1)
    return lambda img: cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)


def calibration_error(est: dict, truth: dict | None) -> dict:
    """How far the refined camera is from the true lens; truth None: the plan's pinhole was exact."""
    from sim.lens import distort, undistorted_rays

    if truth is None:
        return {"truth": "the plan's pinhole (no lens)", "model": est["model"]}
    w, h = truth["width"], truth["height"]
    u, v = np.meshgrid(np.linspace(0.5, w - 0.5, 33), np.linspace(0.5, h - 0.5, 25))
    uv = np.c_[u.ravel(), v.ravel()]
    rays = undistorted_rays(camera_of(truth), truth["k"], uv)
    back = distort(camera_of(est), est["k"], rays)
    d = np.linalg.norm(back - uv, axis=1)
    r = np.linalg.norm(distort(camera_of(est), est["k"], _rotated_onto(rays, undistorted_rays(camera_of(est), est["k"], uv)))
                       - uv, axis=1)
    return {"truth": truth.get("lens"), "model": est["model"],
            "focal_error_pct": 100.0 * ((est["fx"] + est["fy"]) / (truth["fx"] + truth["fy"]) - 1.0),
            "principal_point_error_px": float(np.hypot(est["cx"] - truth["cx"], est["cy"] - truth["cy"])),
            "reprojection_rms_px": float(np.sqrt(np.mean(d ** 2))), "reprojection_max_px": float(d.max()),
            "unrotated_rms_px": float(np.sqrt(np.mean(r ** 2))), "unrotated_max_px": float(r.max())}


def _rotated_onto(rays: np.ndarray, onto: np.ndarray) -> np.ndarray:
    """The normalised coordinates (n, 2) of the rays `rays` (n, 2, z 1) turned by the one rotation that best puts
    them onto `onto` (scipy's Kabsch)."""
    from scipy.spatial.transform import Rotation

    a, b = (np.c_[x, np.ones(len(x))] for x in (rays, onto))
    rot, _ = Rotation.align_vectors(b / np.linalg.norm(b, axis=1)[:, None], a / np.linalg.norm(a, axis=1)[:, None])
    v = rot.apply(a)
    return v[:, :2] / v[:, 2:]
