"""Litchi mission CSV, the full column layout of Litchi Mission Hub's import/export:

latitude, longitude, altitude(m), heading(deg), curvesize(m), rotationdir, gimbalmode,
gimbalpitchangle, actiontype1, actionparam1, ... actiontype15, actionparam15, altitudemode,
speed(m/s), poi_latitude, poi_longitude, poi_altitude(m), poi_altitudemode, photo_timeinterval,
photo_distinterval.

Heights are above the take-off point (altitudemode 0; Litchi has no absolute heights). curvesize 0:
straight lines, a stop at every waypoint. rotationdir (0 clockwise, 1 counter-clockwise) is the
shorter way from each waypoint's heading to the next one's. gimbalmode 2 interpolates the pitch
between waypoints. A photo stop carries the actions rotate aircraft (4, the heading, 0-360), tilt
camera (5, pitch), stay (0, the stop's settle wait in ms), take photo (1) and stay (the shot hold), run
in sequence (sgpg.route.stops): the photo faces the planned
heading whatever Heading Mode the app flies the waypoints in (the heading column counts only in
Custom); a further shot merged onto the same waypoint does the same. The app settings a CSV cannot
carry are in APP_SETTINGS (index.json lists them beside every Litchi file). Litchi wants waypoints at least 0.6 m apart: a pass-through point
closer than that to its neighbour is left out, and photo stops closer than that share one waypoint
(up to three photos, 15 actions). At most 99 waypoints per file (sgpg.mission.parts splits).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

from sgpg.contract.records import write_text_atomic
from sgpg.mission.waypoints import Waypoint, Waypoints, shorter_cw, stands

N_ACTIONS = 15
HEADER = (["latitude", "longitude", "altitude(m)", "heading(deg)", "curvesize(m)", "rotationdir", "gimbalmode",
           "gimbalpitchangle"]
          + [c for k in range(1, N_ACTIONS + 1) for c in (f"actiontype{k}", f"actionparam{k}")]
          + ["altitudemode", "speed(m/s)", "poi_latitude", "poi_longitude", "poi_altitude(m)", "poi_altitudemode",
             "photo_timeinterval", "photo_distinterval"])
MIN_SPACING_M = 0.6
ACTION_STAY, ACTION_PHOTO, ACTION_TILT = 0, 1, 5
MAX_STAY_MS = 32767
ACTION_ROTATE = 4
ACTIONS_PER_PHOTO = 5          # rotate, tilt, stay, photo, stay
APP_SETTINGS = {"heading_mode": "Custom (the CSV's headings between stops; each photo turns the aircraft first "
                                "in any mode)",
                "path_mode": "Straight Lines (the clearance was checked on straight legs)",
                "finish_action": "Land (the last waypoint is the hover point over the take-off spot)",
                "rth_altitude": "at least return_altitude_m of this file (Litchi's CSV cannot carry it)"}


@dataclass
class Row:
    w: Waypoint
    actions: list[tuple[int, float]] = field(default_factory=list)
    end_yaw: float = 0.0          # the heading after the row's actions (a merged shot may turn the aircraft)


def heading_360(deg: float) -> float:
    """A heading as Litchi takes it, in [0, 360) with two decimals."""
    return round(deg % 360.0, 2) % 360.0


def _stay(seconds: float) -> tuple[int, float]:
    return ACTION_STAY, min(int(round(seconds * 1000)), MAX_STAY_MS)


def _photo_actions(w: Waypoint) -> list[tuple[int, float]]:
    return [(ACTION_ROTATE, heading_360(w.yaw_deg)), (ACTION_TILT, round(w.pitch_deg, 2)), _stay(w.stop.settle_s),
            (ACTION_PHOTO, 0), _stay(w.stop.shoot_s)]


def litchi_rows(wps: Waypoints) -> list[Row]:
    """Waypoints merged to Litchi's spacing, with their actions."""
    rows = []
    for st in stands(wps, MIN_SPACING_M, N_ACTIONS // ACTIONS_PER_PHOTO):
        acts = [a for shot in st.shots for a in _photo_actions(shot)]
        rows.append(Row(st.w, acts, st.shots[-1].yaw_deg if st.shots else st.w.yaw_deg))
    return rows


def _line(row: Row, nxt: Row, speed: float) -> list:
    w = row.w
    acts = row.actions + [(-1, 0)] * (N_ACTIONS - len(row.actions))
    return ([f"{w.lat:.9f}", f"{w.lon:.9f}", f"{w.rel:.3f}", f"{heading_360(w.yaw_deg):.2f}", 0,
             0 if shorter_cw(row.end_yaw, nxt.w.yaw_deg) else 1, 2, f"{w.pitch_deg:.2f}"]
            + [v for a in acts for v in a]
            + [0, speed, 0, 0, 0, 0, -1, -1])


def write_litchi(wps: Waypoints, path: Path, speed: float) -> int:
    """Write one mission CSV; returns its number of waypoints."""
    rows = litchi_rows(wps)
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(HEADER)
    for i, r in enumerate(rows):
        out.writerow(_line(r, rows[min(i + 1, len(rows) - 1)], speed))
    write_text_atomic(path, buf.getvalue())
    return len(rows)
