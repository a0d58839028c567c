"""Litchi mission CSV. Litchi takes at most 99 waypoints per mission, so longer flights are split
into consecutive files (mission_001.csv, ...). Altitudes relative to take-off; heading 0-360;
gimbal pitch interpolated between waypoints; action 1 = take photo at photo stops."""

from __future__ import annotations

import csv
from pathlib import Path

from sgpg.export.waypoints import Item

HEADER = ["latitude", "longitude", "altitude(m)", "heading(deg)", "curvesize(m)", "rotationdir", "gimbalmode",
          "gimbalpitchangle", "actiontype1", "actionparam1", "altitudemode", "speed(m/s)", "poi_latitude",
          "poi_longitude", "poi_altitude(m)", "poi_altitudemode", "photo_timeinterval", "photo_distinterval"]
MAX_WAYPOINTS = 99


def write_litchi(items: list[Item], folder: Path, speed: float) -> list[Path]:
    paths = []
    for k in range(0, max(len(items), 1), MAX_WAYPOINTS):
        chunk = items[k:k + MAX_WAYPOINTS]
        path = Path(folder) / f"mission_{k // MAX_WAYPOINTS + 1:03d}.csv"
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(HEADER)
            for it in chunk:
                w.writerow([f"{it.lat:.9f}", f"{it.lon:.9f}", f"{it.rel_alt:.3f}", f"{it.yaw_deg % 360.0:.3f}", 0, 0, 2,
                            f"{it.pitch_deg:.3f}", 1 if it.photo else -1, 0, 0, speed, 0, 0, 0, 0, -1, -1])
        paths.append(path)
    return paths
