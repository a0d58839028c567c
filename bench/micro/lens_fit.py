"""How well each COLMAP camera model can represent the simulated lens at all: the least-squares fit of its
parameters to the P4RTK lens over the frame (the 33 x 25 grid of eval.reconstruction.calibration's error),
started from the true values. The floor below which no self-calibration in that model can go.

    python -m bench.micro.lens_fit

Writes bench/results/lens_fit.json. OPENCV (fx, fy, cx, cy, k1, k2, p1, p2) has no k3; FULL_OPENCV with k4-k6
at 0 is the lens's own model (the FACTORY camera), so its fit is exact.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from bench.common import write
from eval.reconstruction.calibration import calibration_error, camera_of
from sgpg.geometry.camera import get_camera
from sim.lens import distort, get_lens, undistorted_rays

CAMERAS = ("p4rtk", "p4rtk_sim")
MODELS = {"OPENCV": 4, "FULL_OPENCV": 5}            # distortion terms fitted (k1, k2, p1, p2 [, k3])


def _grid(truth: dict) -> tuple[np.ndarray, np.ndarray]:
    w, h = truth["width"], truth["height"]
    u, v = np.meshgrid(np.linspace(0.5, w - 0.5, 33), np.linspace(0.5, h - 0.5, 25))
    uv = np.c_[u.ravel(), v.ravel()]
    return uv, undistorted_rays(camera_of(truth), truth["k"], uv)


def _camera(truth: dict, model: str, p: np.ndarray) -> dict:
    """The camera dict of parameters p (fx, fy, cx, cy, then the fitted distortion terms; k4-k6 at 0)."""
    k = list(p[4:]) + ([0.0, 0.0, 0.0] if model == "FULL_OPENCV" else [])
    return {**truth, "model": model, "fx": p[0], "fy": p[1], "cx": p[2], "cy": p[3], "k": k}


def best_fit(truth: dict, model: str) -> dict:
    """The model's parameters closest to the lens, and calibration_error of them."""
    uv, rays = _grid(truth)
    p0 = np.r_[truth["fx"], truth["fy"], truth["cx"], truth["cy"], truth["k"][:MODELS[model]]]
    def residual(p):
        cam = _camera(truth, model, p)
        return (distort(camera_of(cam), cam["k"], rays) - uv).ravel()

    fit = least_squares(residual, p0)
    return {"model": model, "params": [float(v) for v in fit.x],
            **{k: float(v) for k, v in calibration_error(_camera(truth, model, fit.x), truth).items()
               if isinstance(v, float | np.floating)}}


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("lens_fit")
    if not r:
        return []
    return [("lens_fit", f"the best {x['model']} fit to the P4RTK lens on {x['camera']} ({x['width']} px wide): "
             "the floor of a self-calibration in that model", "-",
             f"{x['reprojection_rms_px']:.2f} px RMS, {x['reprojection_max_px']:.1f} px at most", "-") for x in r["rows"]]


def main() -> None:
    lens = get_lens("p4rtk_2018")
    rows = []
    for name in CAMERAS:
        truth = lens.to_dict(get_camera(name))
        for model in MODELS:
            rows.append({"camera": name, "width": truth["width"], **best_fit(truth, model)})
    write("lens_fit", {"lens": "p4rtk_2018", "rows": rows})


if __name__ == "__main__":
    main()
