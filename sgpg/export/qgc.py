"""QGroundControl .plan (JSON, mission version 2): takeoff, then per stop a waypoint with heading,
MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW and MAV_CMD_IMAGE_START_CAPTURE (one shot), detour points as
plain waypoints, and return to launch. Altitudes relative to take-off (MAV_FRAME_GLOBAL_RELATIVE_ALT)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from sgpg.export.waypoints import Item

NAV_WAYPOINT, NAV_TAKEOFF, NAV_RTL = 16, 22, 20
DO_GIMBAL_MANAGER_PITCHYAW, IMAGE_START_CAPTURE = 1000, 2000
FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 2, 3


def _item(seq: int, command: int, frame: int, params: list, alt=None) -> dict:
    d = {"autoContinue": True, "command": command, "doJumpId": seq, "frame": frame,
         "params": [None if (isinstance(p, float) and math.isnan(p)) else p for p in params], "type": "SimpleItem"}
    if alt is not None:
        d.update({"AMSLAltAboveTerrain": None, "Altitude": alt, "AltitudeMode": 1})
    return d


def write_qgc(items: list[Item], take_off, path: Path, speed: float, hold_s: float) -> None:
    lat0, lon0, h0 = take_off
    mission = []
    seq = 1
    first_alt = items[0].rel_alt if items else 10.0
    mission.append(_item(seq, NAV_TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT, [0, 0, 0, None, lat0, lon0, round(first_alt, 3)],
                         round(first_alt, 3)))
    for it in items:
        seq += 1
        yaw = it.yaw_deg % 360.0
        mission.append(_item(seq, NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT,
                             [hold_s if it.photo else 0, 0, 0, round(yaw, 4), it.lat, it.lon, round(it.rel_alt, 3)],
                             round(it.rel_alt, 3)))
        if it.photo:
            seq += 1
            mission.append(_item(seq, DO_GIMBAL_MANAGER_PITCHYAW, FRAME_MISSION,
                                 [round(it.pitch_deg, 4), 0, float("nan"), float("nan"), 0, 0, 0]))
            seq += 1
            mission.append(_item(seq, IMAGE_START_CAPTURE, FRAME_MISSION, [0, 0, 1, 0, 0, 0, 0]))
    seq += 1
    mission.append(_item(seq, NAV_RTL, FRAME_MISSION, [0, 0, 0, 0, 0, 0, 0]))
    doc = {"fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
           "geoFence": {"circles": [], "polygons": [], "version": 2},
           "rallyPoints": {"points": [], "version": 2},
           "mission": {"cruiseSpeed": speed, "hoverSpeed": speed, "firmwareType": 12, "globalPlanAltitudeMode": 1,
                       "vehicleType": 2, "version": 2, "plannedHomePosition": [lat0, lon0, round(h0, 3)],
                       "items": mission}}
    Path(path).write_text(json.dumps(doc, indent=1))
