"""One mission file's flight as waypoints (shared by every exporter).

A file flies one `FlightPath` from the hover point over the take-off spot and back to it: its first
and last waypoints are that hover point, so that the client's own take-off and landing are the
vertical column under it, the only part of a flight allowed near the ground (sgpg.route.clearance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.mission.geodesy import enu_to_geodetic
from sgpg.mission.heights import Heights
from sgpg.route.flightpath import FlightPath
from sgpg.route.stops import Stop, flight_stops


@dataclass(frozen=True)
class Waypoint:
    enu: np.ndarray          # (3,) local ENU
    lat: float
    lon: float
    rel: float               # above the take-off point
    ellipsoidal: float | None
    amsl: float | None
    yaw_deg: float           # heading, clockwise from north, (-180, 180]
    pitch_deg: float         # gimbal pitch, 0 level, -90 down
    photo: bool              # a photographic stop (else a pass-through point)
    viewpoint_id: int        # -1 for pass-through points
    turn_cw: bool            # the shorter way from this heading to the next waypoint's is clockwise
    stop: Stop | None = None  # a photo stop's parts: the waits every file writes (sgpg.route.stops)


def wrap180(deg: float | np.ndarray):
    """Angle in (-180, 180]."""
    w = (np.asarray(deg, float) + 180.0) % 360.0 - 180.0
    w = np.where(w == -180.0, 180.0, w)
    return float(w) if np.ndim(w) == 0 else w


def shorter_cw(a_deg: float, b_deg: float) -> bool:
    """True when turning from heading a to b clockwise is the shorter way (ties: clockwise)."""
    return wrap180(b_deg - a_deg) >= 0.0


@dataclass(frozen=True)
class Waypoints:
    points: list[Waypoint]
    take_off: tuple[float, float]      # lat, lon of the take-off spot
    heights: Heights

    def __len__(self) -> int:
        return len(self.points)

    @property
    def photos(self) -> int:
        return sum(w.photo for w in self.points)


def waypoints(flight: FlightPath, origin: tuple[float, float, float], heights: Heights, uav=None) -> Waypoints:
    """The waypoints of one file's flight (hover point, ..., hover point); with `uav` (the plan's
    UAVParams) each photo waypoint carries its stop."""
    llh = enu_to_geodetic(flight.points, origin)
    ell, amsl = heights.ellipsoidal(llh), heights.amsl(llh)
    rel = heights.relative(llh)
    yaw = wrap180(flight.yaw_deg)
    n = len(flight)
    stops = flight_stops(flight.yaw_deg, flight.pitch_deg, flight.photo, uav) if uav is not None else [None] * n
    pts = [Waypoint(flight.points[i], float(llh[i, 0]), float(llh[i, 1]), float(rel[i]),
                    None if ell is None else float(ell[i]), None if amsl is None else float(amsl[i]),
                    float(yaw[i]), float(flight.pitch_deg[i]), bool(flight.photo[i]), int(flight.viewpoint_id[i]),
                    shorter_cw(yaw[i], yaw[min(i + 1, n - 1)]), stops[i])
           for i in range(n)]
    return Waypoints(pts, (float(llh[0, 0]), float(llh[0, 1])), heights)


@dataclass
class Stand:
    """One client waypoint: where the vehicle stops, and the photo stops it makes there, in order."""
    w: Waypoint
    shots: list[Waypoint]


def stands(wps: Waypoints, min_spacing_m: float, max_shots: int | None = None) -> list[Stand]:
    """The waypoints as a client with a minimum spacing takes them: a pass-through point closer than that to
    the previous waypoint is left out (the first and the last, the hover point, are kept), a photo stop that
    close replaces a pass-through point or joins the previous stop's shots (up to `max_shots`), taken from
    there (at most `min_spacing_m` from the planned position)."""
    out: list[Stand] = []
    last = len(wps.points) - 1
    for i, w in enumerate(wps.points):
        shots = [w] if w.photo else []
        if out and 0 < i < last and np.linalg.norm(w.enu - out[-1].w.enu) < min_spacing_m:
            prev = out[-1]
            if not w.photo:
                continue
            if not prev.shots and len(out) > 1:          # a pass-through point right before a stop: the stop replaces it
                out[-1] = Stand(w, shots)
                continue
            if prev.shots and (max_shots is None or len(prev.shots) < max_shots):
                prev.shots.append(w)                     # another shot from the same spot
                continue
        out.append(Stand(w, shots))
    return out
