"""Ground control points: targets laid on open ground of the site, surveyed, and marked in the photographs.

What a survey crew does, simulated: `count` targets are laid on the ground inside the site where nothing stands
over them or within `clear_m` (a roof or a tree would hide them), spread over the site (the first nearest a
corner, each next one the farthest from those already laid); each is surveyed with a GNSS RTK rover
(`survey_sigma_m`, 1 cm horizontal and 2 cm vertical 1-sigma, a rover's stated accuracy on a short baseline);
an operator then marks each target's centre in every photograph it is seen in (`mark_sigma_px`).

Idealisations, stated: the targets are not drawn into the photographs (their marks are the true projection of
the centre through the true camera and lens, plus the marking noise), and every photograph that sees a target
unoccluded within the frame is marked. Writes flight/gcp.json: the surveyed coordinates and the marks (image,
pixel in COLMAP's convention); the true positions are kept beside them for the evaluation only.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sgpg.errors import InputError
from sgpg.options import opt
from sgpg.parsing import parse_vector3

log = logging.getLogger(__name__)

GCP_FORMAT = 1
EDGE_PX = 5.0            # a target closer than this to the frame's edge is not marked


@dataclass(frozen=True)
class GcpConfig:
    count: int = opt(0, "ground control points laid on open ground of the site, surveyed and marked in the images; "
                     "SfM then fits the model to them (0: none, the default)", flag="gcp", metavar="N")
    survey_sigma_m: tuple[float, float, float] = opt((0.01, 0.01, 0.02), "1-sigma of their surveyed coordinates, m "
                                                     "(east, north, up: a GNSS RTK rover's stated accuracy)",
                                                     parse=parse_vector3, metavar="E,N,U")
    mark_sigma_px: float = opt(0.5, "1-sigma of a target centre marked in an image, px")
    clear_m: float = opt(2.0, "nothing may stand within this distance of a target, m")

    def __post_init__(self):
        if self.count < 0 or (0 < self.count < 3):
            raise InputError(f"gcp count must be 0 (none) or at least 3 (a similarity needs three), got {self.count}")
        if self.mark_sigma_px < 0 or min(self.survey_sigma_m) < 0 or self.clear_m < 0:
            raise InputError("gcp sigmas and clearance must be 0 or more")


def _open_ground(world, xy: np.ndarray, ground_z: float, top_z: float, clear_m: float,
                 footprints: list) -> np.ndarray:
    """(n,) bool: open ground: outside every object's footprint grown by clear_m (scene.json objects), and
    the first surface straight below the point and the ring of 8 around it at clear_m lies level (within
    0.3 m); without footprints in the scene, that surface must also be within 1 m of the take-off ground."""
    from shapely import contains_xy
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    ok = np.ones(len(xy), bool)
    if footprints:
        grown = unary_union([Polygon(f).buffer(clear_m) for f in footprints if len(f) >= 3])
        ok &= ~contains_xy(grown, xy[:, 0], xy[:, 1])
    ring = clear_m * np.c_[np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)]
    for i in np.flatnonzero(ok):
        probes = xy[i] + np.vstack([[0.0, 0.0], ring])
        z = np.array([world.ground_below(x, y, top_z, np.inf) for x, y in probes])
        ok[i] = bool(np.isfinite(z).all() and np.ptp(z) < 0.3 and (footprints or abs(z[0] - ground_z) < 1.0))
    return ok


def lay_targets(world, area: np.ndarray, ground_z: float, top_z: float, cfg: GcpConfig, footprints: list = (),
                step: float = 2.0):
    """(count, 3) target positions on open ground inside area ((2, 2) min/max corners), spread out."""
    lo, hi = area[0] + cfg.clear_m, area[1] - cfg.clear_m
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + 1e-9, step), np.arange(lo[1], hi[1] + 1e-9, step))
    cand = np.c_[gx.ravel(), gy.ravel()]
    cand = cand[_open_ground(world, cand, ground_z, top_z, cfg.clear_m, list(footprints))] if len(cand) else cand
    if len(cand) < cfg.count:
        raise InputError(f"only {len(cand)} places on open ground for {cfg.count} ground control points "
                         f"(nothing within {cfg.clear_m:g} m): lay fewer")
    chosen = [int(np.argmin(cand.sum(axis=1)))]                    # nearest the south-west corner
    d = np.linalg.norm(cand - cand[chosen[0]], axis=1)
    while len(chosen) < cfg.count:
        chosen.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(cand - cand[chosen[-1]], axis=1))
    xy = cand[chosen]
    z = np.array([world.ground_below(x, y, top_z, ground_z) for x, y in xy])
    return np.c_[xy, z]


def _pixels(cam_from_world: np.ndarray, X: np.ndarray, camera, lens) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) pixels of world points X in a photograph (COLMAP convention) and (n,) depth."""
    from sim.lens import distort

    xc = X @ cam_from_world[:, :3].T + cam_from_world[:, 3]
    z = xc[:, 2]
    xy = xc[:, :2] / np.where(z > 1e-6, z, np.nan)[:, None]
    if lens is None:
        return np.c_[camera.fx * xy[:, 0] + camera.cx, camera.fy * xy[:, 1] + camera.cy], z
    ok = np.isfinite(xy).all(axis=1)
    uv = np.full_like(xy, np.nan)
    if ok.any():
        uv[ok] = distort(lens.true_camera(camera), lens.k, xy[ok])
    return uv, z


def _unoccluded(world, X: np.ndarray, centre: np.ndarray, short_m: float = 1.0) -> np.ndarray:
    """(n,) bool: the segment from each target (2 cm up) to short_m before the camera centre hits nothing."""
    start = X + [0.0, 0.0, 0.02]
    d = centre - start
    end = centre - d / np.linalg.norm(d, axis=1, keepdims=True) * short_m
    hits = world.p.rayTestBatch(start.tolist(), end.tolist(), physicsClientId=world.cid)
    return np.array([h[0] < 0 for h in hits])


def marks(world, captures, camera, lens, targets: np.ndarray, cfg: GcpConfig, rng) -> list[dict]:
    """The marks of every target in every photograph that sees it (image, gcp index, pixel)."""
    out = []
    for c in captures:
        uv, z = _pixels(np.asarray(c.cam_from_world, float), targets, camera, lens)
        inside = (z > 0) & np.isfinite(uv).all(axis=1)
        inside &= (uv[:, 0] >= EDGE_PX) & (uv[:, 0] <= camera.width - EDGE_PX)
        inside &= (uv[:, 1] >= EDGE_PX) & (uv[:, 1] <= camera.height - EDGE_PX)
        idx = np.flatnonzero(inside)
        if len(idx):
            idx = idx[_unoccluded(world, targets[idx], np.asarray(c.position_actual, float))]
        for k in idx:
            out.append({"image": c.image, "gcp": int(k), "uv": (uv[k] + rng.normal(0.0, cfg.mark_sigma_px, 2)).tolist()})
    return out


def write_gcps(path: Path, world, captures, camera, lens, area: np.ndarray, ground_z: float, top_z: float,
               cfg: GcpConfig, seed: int, footprints: list = ()) -> dict:
    """Lay, survey and mark the targets; write gcp.json at path; its document."""
    rng = np.random.default_rng([seed, 0x6C9])
    true = lay_targets(world, area, ground_z, top_z, cfg, footprints)
    surveyed = true + rng.normal(0.0, 1.0, true.shape) * np.asarray(cfg.survey_sigma_m)
    doc = {"format": GCP_FORMAT, "survey_sigma_m": list(cfg.survey_sigma_m), "mark_sigma_px": cfg.mark_sigma_px,
           "points": [{"id": f"GCP{k + 1}", "surveyed": s.tolist(), "true": t.tolist()}
                      for k, (s, t) in enumerate(zip(surveyed, true))],
           "marks": marks(world, captures, camera, lens, true, cfg, rng)}
    seen = {m["gcp"] for m in doc["marks"]}
    log.info("ground control: %d targets laid, %d seen, %d marks", len(true), len(seen), len(doc["marks"]))
    path.write_text(json.dumps(doc, indent=1))
    return doc
