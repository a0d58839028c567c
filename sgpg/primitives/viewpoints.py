"""Viewpoints for targets (section 3.2.1, Eq. 1, Fig. 4).

For target s with normal n the viewpoint is v = s + d n, d the distance that gives the asked GSD,
looking along -n; heading and gimbal pitch come from Eq. 1 (sgpg.geometry.orientation). A viewpoint is valid
when it is outside the SDSM obstacle (with margin), no higher than `max_altitude_m` above the
ground, its gimbal pitch lies within [pitch_min_deg, pitch_max_deg], and its sight line to s
crosses no proxy face. An invalid one is adjusted: candidates on the sphere of radius d around s,
on rings of growing angle around n (every `ring_step_deg` up to `max_angle_deg`, `n_azimuth` per
ring), the first valid one (smallest angle, then azimuth order) is taken. A target with no valid
candidate is reported as unplaceable (ids kept), never silently dropped.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from sgpg.constants import MAX_ALTITUDE_M, MIN_HEIGHT_M
from sgpg.errors import InputError
from sgpg.geometry.camera import Camera
from sgpg.geometry.orientation import direction, yaw_pitch_of
from sgpg.geometry.raycast import Raycaster
from sgpg.geometry.vectors import perpendicular_basis
from sgpg.primitives.sampling import Samples
from sgpg.site.sdsm import SDSM

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ViewpointConfig:
    gsd_m: float
    max_angle_deg: float = 60.0       # largest tilt of the adjusted view from the normal
    ring_step_deg: float = 5.0
    n_azimuth: int = 16
    pitch_min_deg: float = -90.0
    pitch_max_deg: float = 30.0
    max_altitude_m: float = MAX_ALTITUDE_M   # above the ground (a common regulatory ceiling)
    min_height_m: float = MIN_HEIGHT_M       # above the ground (sgpg.constants.MIN_HEIGHT_M)
    sight_skip_m: float = 0.05        # the first metres of a sight line leave the target's surface


SET_FIELDS = ("unplaceable", "too_low", "lost_to_height")      # sample-id lists of the whole set, not one entry per view


@dataclass(frozen=True)
class Viewpoints:
    position: np.ndarray      # (n, 3) float, world ENU
    yaw: np.ndarray           # (n,) float radians, clockwise from north
    pitch: np.ndarray         # (n,) float radians, 0 level, -pi/2 nadir
    target: np.ndarray        # (n, 3) float
    normal: np.ndarray        # (n, 3) float, the target's normal
    kind: np.ndarray          # (n,) int primitive kind (sgpg.primitives.sampling)
    primitive: np.ndarray     # (n,) int primitive id
    sample: np.ndarray        # (n,) int index of the target in the Samples it came from
    adjusted: np.ndarray      # (n,) bool, moved from s + d n
    unplaceable: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # sample indices
    too_low: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # sample indices whose view along
                                                                                  # the normal was below min height
    lost_to_height: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # of those, the ones left
                                                         # without a view whose view along the normal was otherwise clear

    def __len__(self) -> int:
        return len(self.yaw)

    @property
    def directions(self) -> np.ndarray:
        return direction(self.yaw, self.pitch)

    def subset(self, mask: np.ndarray) -> "Viewpoints":
        names = [f for f in self.__dataclass_fields__ if f not in SET_FIELDS]
        return Viewpoints(*(getattr(self, f)[mask] for f in names), **{f: getattr(self, f) for f in SET_FIELDS})

    @staticmethod
    def concat(parts: list["Viewpoints"]) -> "Viewpoints":
        names = [f for f in Viewpoints.__dataclass_fields__ if f not in SET_FIELDS]
        # parts cut from one set carry its sample-id lists each: keep every id once
        return Viewpoints(*(np.concatenate([getattr(p, f) for p in parts]) for f in names),
                          **{f: np.unique(np.concatenate([getattr(p, f) for p in parts])) for f in SET_FIELDS})


def cone_directions(normals: np.ndarray, cfg: ViewpointConfig) -> np.ndarray:
    """(n, k, 3) candidate directions around each normal, ring by ring (smallest angle first)."""
    angles = np.radians(np.arange(cfg.ring_step_deg, cfg.max_angle_deg + 1e-9, cfg.ring_step_deg))
    az = 2 * np.pi * np.arange(cfg.n_azimuth) / cfg.n_azimuth
    a, b = perpendicular_basis(normals)                           # (n, 3) each
    ca, sa = np.cos(angles)[:, None], np.sin(angles)[:, None]     # (r, 1)
    ring = (ca[None, :, :, None] * normals[:, None, None, :]
            + sa[None, :, :, None] * (np.cos(az)[None, None, :, None] * a[:, None, None, :]
                                      + np.sin(az)[None, None, :, None] * b[:, None, None, :]))
    return ring.reshape(len(normals), -1, 3)


def valid_views(targets: np.ndarray, views: np.ndarray, sdsm: SDSM, rc: Raycaster, cfg: ViewpointConfig,
                normals: np.ndarray) -> np.ndarray:
    """(n,) bool for viewpoint positions views (n, 3) looking at targets (n, 3)."""
    ok = ~sdsm.inside(views)
    ok &= views[:, 2] - sdsm.ground_z <= cfg.max_altitude_m
    ok &= views[:, 2] - sdsm.ground_z >= cfg.min_height_m
    _, pitch = yaw_pitch_of(targets - views)
    ok &= (pitch >= np.radians(cfg.pitch_min_deg) - 1e-9) & (pitch <= np.radians(cfg.pitch_max_deg) + 1e-9)
    idx = np.flatnonzero(ok)
    if len(idx):
        start = targets[idx] + normals[idx] * 1e-3
        ok[idx] = rc.segments_clear(start, views[idx], skip_start=cfg.sight_skip_m)
    return ok


def place_viewpoints(samples: Samples, camera: Camera, sdsm: SDSM, rc: Raycaster, cfg: ViewpointConfig,
                     mask: np.ndarray | None = None) -> Viewpoints:
    """Viewpoints for the targets `samples[mask]` (all by default)."""
    d = camera.distance_for_gsd(cfg.gsd_m)
    if d > cfg.max_altitude_m:
        raise InputError(f"GSD {cfg.gsd_m * 100:.2f} cm/px needs a shooting distance of {d:.1f} m, above the "
                         f"altitude limit of {cfg.max_altitude_m:.0f} m (lower the GSD or raise --max-altitude)")
    idx = np.flatnonzero(np.ones(len(samples), bool) if mask is None else mask)
    s, n = samples.position[idx], samples.normal[idx]
    views = s + d * n
    low = views[:, 2] - sdsm.ground_z < cfg.min_height_m
    ok = valid_views(s, views, sdsm, rc, cfg, n)
    clear_low = np.zeros(len(idx), bool)               # low views that would be valid without the height limit
    if low.any():
        li = np.flatnonzero(low)
        clear_low[li] = valid_views(s[li], views[li], sdsm, rc, replace(cfg, min_height_m=-np.inf), n[li])
    adjusted = np.zeros(len(idx), bool)
    bad = np.flatnonzero(~ok)
    if len(bad) and cfg.max_angle_deg >= cfg.ring_step_deg:
        cand = cone_directions(n[bad], cfg)                     # (b, k, 3)
        k = cand.shape[1]
        cpos = s[bad, None, :] + d * cand
        cvalid = valid_views(np.repeat(s[bad], k, axis=0), cpos.reshape(-1, 3), sdsm, rc, cfg,
                             np.repeat(n[bad], k, axis=0)).reshape(len(bad), k)
        has = cvalid.any(axis=1)
        first = cvalid.argmax(axis=1)
        fixed = bad[has]
        views[fixed] = cpos[has, first[has]]
        adjusted[fixed] = True
        ok[fixed] = True
    placed = np.flatnonzero(ok)
    # Eq. 1 with the sight s - v (an adjusted view no longer looks along -n); a nadir view turns its
    # image width along the primitive's u axis. Eq. 1's two Rodrigues rotations reduce to the heading
    # and pitch of the sight (tests check eq1_yaw_pitch against yaw_pitch_of, nadir views included);
    # the closed form runs on all views at once (the per-view loop took 11 s on 15,000 views).
    u = samples.u_axis[idx[placed]]
    yaw, pitch = yaw_pitch_of(s[placed] - views[placed], nadir_yaw=np.arctan2(-u[:, 1], u[:, 0]))
    unplaceable = idx[~ok]
    if low.any():
        log.warning("%d views along the normal are below the %.1f m minimum height above the ground: %d tilted up to "
                    "clear it, %d targets with an otherwise clear view left without one", int(low.sum()),
                    cfg.min_height_m, int((low & ok).sum()), int((clear_low & ~ok).sum()))
    if len(unplaceable):
        log.warning("%d targets have no clear viewpoint (sample ids %s%s)", len(unplaceable),
                    unplaceable[:10].tolist(), "..." if len(unplaceable) > 10 else "")
    log.info("viewpoints: %d placed (%d adjusted), %d unplaceable", len(placed), int(adjusted[placed].sum()),
             len(unplaceable))
    return Viewpoints(views[placed], yaw, pitch, s[placed], n[placed], samples.kind[idx[placed]],
                      samples.primitive[idx[placed]], idx[placed], adjusted[placed], unplaceable, idx[low],
                      idx[clear_low & ~ok])
