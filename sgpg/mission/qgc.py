"""QGroundControl .plan (JSON; mission version 2), one file per firmware, MAVLink commands:

- take-off: MAV_CMD_NAV_TAKEOFF (22) above the take-off spot, to the hover point's height; then
  MAV_CMD_DO_CHANGE_SPEED (178: ground speed, the plan's cruise speed, throttle unchanged), so that no
  firmware flies its own default (ArduPilot's WPNAV_SPEED is 10 m/s, twice the plan's 5);
- every waypoint: MAV_CMD_NAV_WAYPOINT (16), param1 hold 0 s, param4 yaw (PX4 turns to it; ArduPilot
  ignores it);
- at a photo stop, after its waypoint, the stop of sgpg.route.stops in the order that makes the firmware
  finish the turn and the gimbal and settle before the shutter:
  PX4: the waypoint completes only once its heading is reached (MIS_YAW_ERR), then
  MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW (1000: pitch, yaw 0 relative to the body, rates NaN, flags 12 =
  GIMBAL_MANAGER_FLAGS_ROLL_LOCK | PITCH_LOCK: roll and pitch in the earth frame, so the pitch is from
  the horizon), MAV_CMD_NAV_DELAY (93: param1 the gimbal's time plus the settle wait, -1 for the clock
  fields), MAV_CMD_IMAGE_START_CAPTURE (2000: camera 0, interval 0, one image), MAV_CMD_NAV_DELAY (the
  shot hold, so that the vehicle does not move on as the camera fires);
  ArduPilot: MAV_CMD_CONDITION_YAW (115: absolute angle, the plan's yaw rate, direction 0 = the shorter
  way; PX4 rejects a mission with this command), the gimbal command, MAV_CMD_NAV_DELAY (the turn, the
  gimbal and the settle wait: ArduPilot runs the do-commands after a navigation command while the next
  navigation command runs, CONDITION_YAW holding the gimbal command back until the turn is done), the
  capture (run at the start of the next delay, once the first has passed), the shot hold. Its parameter
  file sets WP_YAW_BEHAVIOR 0, so that the heading is held along the legs and each turn is from the
  previous stop's heading, as the stop was sized;
- end: MAV_CMD_NAV_LAND (21) at the take-off spot (the last waypoint is straight above it).

ArduPilot keeps a mission item's angles as whole degrees (it truncates 12.99 to 12): its files carry them
rounded to whole degrees, so that what it flies is the nearest degree, not up to one degree less.

Frames: MAV_FRAME_GLOBAL_RELATIVE_ALT (3, heights above take-off; QGC AltitudeMode 1) or
MAV_FRAME_GLOBAL (0, above mean sea level; AltitudeMode 2). MAVLink has no ellipsoidal frame.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from sgpg.contract.records import write_text_atomic
from sgpg.mission.waypoints import Waypoints

NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF, NAV_DELAY, DO_CHANGE_SPEED = 16, 21, 22, 93, 178
SPEED_GROUND = 1                    # DO_CHANGE_SPEED param1: ground speed
CONDITION_YAW, DO_GIMBAL_MANAGER_PITCHYAW, IMAGE_START_CAPTURE = 115, 1000, 2000
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 0, 2, 3
GIMBAL_EARTH_PITCH = 4 | 8          # GIMBAL_MANAGER_FLAGS_ROLL_LOCK | GIMBAL_MANAGER_FLAGS_PITCH_LOCK
FIRMWARE = {"px4": 12, "ardupilot": 3}          # MAV_AUTOPILOT
VEHICLE_QUADROTOR = 2
NAN = float("nan")


def _item(seq: int, command: int, frame: int, params: list, alt_mode: int | None = None) -> dict:
    d = {"autoContinue": True, "command": command, "doJumpId": seq, "frame": frame,
         "params": [None if (isinstance(p, float) and math.isnan(p)) else p for p in params], "type": "SimpleItem"}
    if alt_mode is not None:
        d.update({"AMSLAltAboveTerrain": None, "Altitude": params[6], "AltitudeMode": alt_mode})
    return d


def _height(w, amsl: bool) -> float:
    return round(w.amsl if amsl else w.rel, 3)


def _angle(deg: float, firmware: str) -> float:
    """An angle as the firmware keeps it: whole degrees (rounded) for ArduPilot, millidegrees for PX4."""
    return float(round(deg)) if firmware == "ardupilot" else round(deg, 3)


def _delay(seconds: float) -> tuple[int, int, list]:
    return NAV_DELAY, FRAME_MISSION, [round(seconds, 3), -1, -1, -1, 0, 0, 0]


def _photo_items(w, firmware: str, yaw_rate_dps: float) -> list[tuple[int, int, list]]:
    st = w.stop
    gimbal = (DO_GIMBAL_MANAGER_PITCHYAW, FRAME_MISSION,
              [_angle(w.pitch_deg, firmware), 0.0, NAN, NAN, GIMBAL_EARTH_PITCH, 0, 0])
    shot = (IMAGE_START_CAPTURE, FRAME_MISSION, [0, 0, 1, 0, 0, 0, 0])
    if firmware == "ardupilot":
        yaw = (CONDITION_YAW, FRAME_MISSION, [_angle(w.yaw_deg, firmware) % 360.0, round(yaw_rate_dps, 3), 0, 0, 0, 0, 0])
        return [yaw, gimbal, _delay(st.to_shot_s), shot, _delay(st.shoot_s)]
    return [gimbal, _delay(st.gimbal_s + st.settle_s), shot, _delay(st.shoot_s)]


def qgc_document(wps: Waypoints, firmware: str, speed: float, yaw_rate_dps: float, note: dict) -> dict:
    amsl = wps.heights.ref == "amsl"
    frame, alt_mode = (FRAME_GLOBAL, 2) if amsl else (FRAME_GLOBAL_RELATIVE_ALT, 1)
    lat0, lon0 = wps.take_off
    pts = wps.points
    items, seq = [], 0
    items.append(_item(seq := seq + 1, NAV_TAKEOFF, frame, [0, 0, 0, NAN, lat0, lon0, _height(pts[0], amsl)], alt_mode))
    items.append(_item(seq := seq + 1, DO_CHANGE_SPEED, FRAME_MISSION, [SPEED_GROUND, round(speed, 3), -1, 0, 0, 0, 0]))
    for w in pts:
        items.append(_item(seq := seq + 1, NAV_WAYPOINT, frame,
                           [0, 0, 0, _angle(w.yaw_deg, firmware) % 360.0, w.lat, w.lon, _height(w, amsl)], alt_mode))
        if w.photo:
            for cmd, fr, params in _photo_items(w, firmware, yaw_rate_dps):
                items.append(_item(seq := seq + 1, cmd, fr, params))
    items.append(_item(seq := seq + 1, NAV_LAND, frame, [0, 0, 0, NAN, lat0, lon0, 0.0], alt_mode))
    home_alt = pts[0].amsl - pts[0].rel if pts[0].amsl is not None else wps.heights.takeoff_h   # display only
    return {"fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2},
            "mission": {"cruiseSpeed": speed, "hoverSpeed": speed, "firmwareType": FIRMWARE[firmware],
                        "globalPlanAltitudeMode": alt_mode, "vehicleType": VEHICLE_QUADROTOR, "version": 2,
                        "plannedHomePosition": [lat0, lon0, round(home_alt, 3)], "items": items},
            "sgpg": note}


def write_qgc(wps: Waypoints, path: Path, firmware: str, speed: float, yaw_rate_dps: float, note: dict) -> int:
    """Write one .plan; returns its number of mission items."""
    doc = qgc_document(wps, firmware, speed, yaw_rate_dps, note)
    write_text_atomic(path, json.dumps(doc, indent=1))
    return len(doc["mission"]["items"])
