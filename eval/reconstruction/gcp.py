"""Ground control in the reconstruction: the sparse model, already aligned to the reported camera positions,
moved onto the surveyed targets (RUN/flight/gcp.json, sim.gcp).

Each target marked in at least two registered images is triangulated from its marks (pycolmap's multi-view
triangulation of the bearing vectors, through the estimated camera and lens); with three or more, the 3D
similarity from the model to the surveyed coordinates (pycolmap.estimate_sim3d, least squares over all of
them) is applied to the model, cameras and points. This corrects what the camera positions cannot: a bias
shared by a sortie's RTK fixes, an uncorrected lever arm. The summary gives the residuals at the targets
before and after, and at the true target positions the flight kept, the error the survey itself left.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from sgpg.errors import InputError

log = logging.getLogger(__name__)

SPREAD_M = 1.0           # the targets must span a plane: the second-largest spread of their positions, m
PLAUSIBLE = {"scale": 0.01, "rotation_deg": 1.0, "shift_m": 2.0}   # a larger correction is a marking error


def read_gcps(path: Path) -> dict:
    """flight/gcp.json, checked enough to be used."""
    try:
        doc = json.loads(Path(path).read_text())
        pts = [np.asarray(p["surveyed"], float) for p in doc["points"]]
        marks = [(str(m["image"]), int(m["gcp"]), np.asarray(m["uv"], float)) for m in doc["marks"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a ground-control file ({exc})") from None
    if any(p.shape != (3,) for p in pts) or any(not 0 <= k < len(pts) or uv.shape != (2,) for _, k, uv in marks):
        raise InputError(f"{path}: a point or mark is malformed")
    return doc | {"_surveyed": np.array(pts).reshape(-1, 3), "_marks": marks}


def triangulate(rec, doc: dict) -> dict[int, np.ndarray]:
    """Target index -> model position of every target marked in at least two registered images."""
    import pycolmap

    by_name = {im.name: im for im in rec.images.values() if im.has_pose}
    rays: dict[int, tuple[list, list]] = {}
    for image, k, uv in doc["_marks"]:
        im = by_name.get(Path(image).name)
        if im is None:
            continue
        xy = rec.cameras[im.camera_id].cam_from_img(uv.reshape(1, 2)).reshape(2)
        poses, bearings = rays.setdefault(k, ([], []))
        poses.append(im.cam_from_world().matrix())
        bearings.append(np.r_[xy, 1.0] / np.linalg.norm(np.r_[xy, 1.0]))
    out = {}
    for k, (poses, bearings) in rays.items():
        if len(poses) >= 2:
            X = pycolmap.triangulate_multi_view_point(poses, np.array(bearings))
            if X is not None:
                out[k] = np.asarray(X, float).reshape(3)
    return out


def _rms(a: np.ndarray, b: np.ndarray) -> dict:
    d = a - b
    return {"xy_m": float(np.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1)))), "z_m": float(np.sqrt(np.mean(d[:, 2] ** 2)))}


def _implausible(sim3, model: np.ndarray) -> str | None:
    """What makes a fitted correction too large to be the positions' error, or None."""
    angle = float(np.degrees(sim3.rotation.angle()))
    shift = float(np.linalg.norm(np.mean([sim3 * x for x in model], axis=0) - model.mean(axis=0)))
    if abs(sim3.scale - 1.0) > PLAUSIBLE["scale"]:
        return f"a scale of {sim3.scale:.4f}"
    if angle > PLAUSIBLE["rotation_deg"]:
        return f"a rotation of {angle:.2f} deg"
    if shift > PLAUSIBLE["shift_m"]:
        return f"{shift:.2f} m"
    return None


def georegister(rec, doc: dict) -> dict:
    """Move rec onto the surveyed targets in place (three or more triangulated); what was done, as a dict."""
    import pycolmap

    seen = triangulate(rec, doc)
    out = {"targets": len(doc["_surveyed"]), "triangulated": len(seen), "marks": len(doc["_marks"]), "applied": False}
    if len(seen) < 3:
        log.warning("ground control: %d of %d targets triangulated, fewer than three: the model is left as aligned "
                    "to the camera positions", len(seen), len(doc["_surveyed"]))
        return out
    ids = sorted(seen)
    model = np.array([seen[k] for k in ids])
    surveyed = doc["_surveyed"][ids]
    spread = np.linalg.svd(surveyed - surveyed.mean(axis=0), compute_uv=False)
    if spread[1] < SPREAD_M:
        log.warning("ground control: the %d triangulated targets lie on a line (spread %.2f m): the model is left as "
                    "aligned to the camera positions", len(ids), spread[1])
        return out | {"refused": "collinear"}
    sim3 = pycolmap.estimate_sim3d(model, surveyed)
    if sim3 is None:
        log.warning("ground control: no similarity could be estimated; the model is left as it was")
        return out
    why = _implausible(sim3, model)
    if why:
        log.warning("ground control: the fit would move the model by %s, more than the positions can be off (a "
                    "target marked wrongly?): the model is left as aligned to the camera positions", why)
        return out | {"refused": why}
    rec.transform(sim3)
    moved = np.array([sim3 * x for x in model])
    true = np.array([doc["points"][k].get("true", doc["points"][k]["surveyed"]) for k in ids], float)
    out |= {"applied": True, "scale": float(sim3.scale), "shift_m": (moved - model).mean(axis=0).tolist(),
            "residual_before": _rms(model, surveyed), "residual_after": _rms(moved, surveyed),
            "to_true_before": _rms(model, true), "to_true_after": _rms(moved, true)}
    log.info("ground control: %d targets, model moved by %s m, residual %.3f m horizontal, %.3f m vertical", len(ids),
             np.round(out["shift_m"], 3).tolist(), out["residual_after"]["xy_m"], out["residual_after"]["z_m"])
    return out
