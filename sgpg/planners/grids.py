"""Baseline planners that produce the same plan.json as SGP-G, so later stages treat them alike.

- `oblique`: the regular five-direction pattern of oblique photogrammetry (the paper's field
  baseline, section 4.4): stations on a grid at a fixed altitude, each taking a nadir image and
  four obliques at pitch -45 deg towards north, east, south and west;
- `nadir`: the same grid with nadir images only.
The altitude is the distance that gives the asked GSD on the ground; if that is not above the
highest obstacle plus the safety margin, the altitude is raised (and a warning logged). The grid
spacing follows the nadir footprint and the overlap. The area covered is the site's targets (the
proxy's bounds when the scene has no area) plus half a nadir footprint, and it is covered as an
oblique survey covers it: the nadir images on the grid over it, each oblique direction on the same grid
shifted outward by the oblique offset (altitude x tan 45 deg), so that every image's optical axis meets
the ground inside the area and the outer facades are seen face-on by the obliques flown beyond them
(as the survey planners do, which fly each oblique direction over the area moved back along the look
direction). Each view's target is where its optical axis meets the proxy (the ground plane if it meets
nothing).
"""

from __future__ import annotations

import logging

import numpy as np

from sgpg.errors import InputError
from sgpg.geometry.camera import Camera
from sgpg.geometry.orientation import direction
from sgpg.primitives.candidates import GeometryConfig
from sgpg.primitives.sampling import GRID
from sgpg.primitives.viewpoints import Viewpoints
from sgpg.site.build import Site

log = logging.getLogger(__name__)

OBLIQUE_PITCH_DEG = -45.0


def grid_viewpoints(kind: str, site: Site, camera: Camera, cfg: GeometryConfig) -> Viewpoints:
    """The grid's viewpoints over the site's proxy, outside its SDSM."""
    if kind not in ("oblique", "nadir"):
        raise InputError(f"unknown baseline {kind!r} (oblique, nadir)")
    sdsm = site.sdsm
    alt = camera.distance_for_gsd(cfg.gsd_m)
    need = float(sdsm.safe.max()) - sdsm.ground_z + 1.0
    if alt < need:
        log.warning("baseline altitude %.1f m for GSD %.3f is below the obstacles (%.1f m); flying at %.1f m",
                    alt, cfg.gsd_m, need, need)
        alt = need
    if alt < cfg.min_height_m:
        log.warning("baseline altitude %.1f m is below the %.1f m minimum height; flying at it", alt, cfg.min_height_m)
        alt = cfg.min_height_m
    if alt > cfg.max_altitude_m:
        raise InputError(f"baseline altitude {alt:.0f} m exceeds the altitude limit {cfg.max_altitude_m:.0f} m")
    fw, fh = camera.footprint(alt)
    sx, sy = camera.spacing_at(alt, cfg.forward, cfg.side)
    covered = site.mesh.bounds[:, :2] if site.area is None else site.area.targets
    lo, hi = covered[0] - [fw / 2, fh / 2], covered[1] + [fw / 2, fh / 2]
    if kind == "nadir":
        yaws, pitches = [0.0], [-90.0]
    else:
        yaws, pitches = [0.0, 0.0, 90.0, 180.0, -90.0], [-90.0] + [OBLIQUE_PITCH_DEG] * 4
    offset = alt * np.tan(np.radians(90.0 + np.array(pitches)))        # station to where its axis meets the ground
    xs = np.arange(lo[0], hi[0] + 1e-9, sx)
    ys = np.arange(lo[1], hi[1] + 1e-9, sy)
    gx, gy = np.meshgrid(xs, ys)
    gx[1::2] = gx[1::2, ::-1]                       # serpentine rows: a natural flying order
    stations = np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, sdsm.ground_z + alt)]
    yaw = np.radians(np.repeat(yaws, len(stations)))
    pitch = np.radians(np.repeat(pitches, len(stations)))
    back = np.repeat(offset, len(stations))[:, None] * np.c_[np.sin(yaw), np.cos(yaw), np.zeros(len(yaw))]
    pos = np.tile(stations, (len(yaws), 1)) - back  # each direction's own grid, moved back along its look
    ok = ~sdsm.inside(pos)
    pos, yaw, pitch = pos[ok], yaw[ok], pitch[ok]
    d = direction(yaw, pitch)
    t, face = site.raycaster.cast(pos, d)
    hit = np.isfinite(t)
    t_ground = (pos[:, 2] - sdsm.ground_z) / np.maximum(-d[:, 2], 1e-9)
    target = pos + d * np.where(hit, t, t_ground)[:, None]
    normal = np.where(hit[:, None], site.raycaster.face_normals[np.where(hit, face, 0)], [0.0, 0.0, 1.0])
    n = len(pos)
    log.info("%s baseline: %d grid(s) of %d stations at %.1f m, %d views outside the obstacles", kind, len(yaws),
             len(stations), alt, n)
    return Viewpoints(pos, yaw, pitch, target, normal, np.full(n, GRID), np.arange(n), np.full(n, -1),
                      np.zeros(n, bool))

