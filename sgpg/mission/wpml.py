"""DJI WPML mission (.kmz): wpmz/template.kml and wpmz/waylines.wpml (namespace wpmz/1.0.6, the version
DJI Pilot 2 and FlightHub 2 write today), element by element as DJI's WPML reference (Cloud API,
"DJI WPML") lists them.

missionConfig (both files): flyToWaylineMode safely, finishAction autoLand (the last waypoint is
the hover point over the take-off spot), exitOnRCLost executeLostAction with executeRCLostAction
goBack, takeOffSecurityHeight, globalTransitionalSpeed, globalRTHHeight (above the highest point
of the safety surface, so a return home flies over everything), droneInfo and payloadInfo.

template.kml: author, createTime and updateTime (fixed, so that the same plan gives the same bytes),
missionConfig, Folder: templateType waypoint, templateId, waylineCoordinateSysParam (coordinateMode
WGS84; heightMode relativeToStartPoint or EGM96), autoFlightSpeed, globalHeight, gimbalPitchMode
usePointSetting, globalWaypointHeadingParam, globalWaypointTurnMode
toPointAndStopWithDiscontinuityCurvature (straight lines, a stop at every waypoint); each
Placemark: Point, index, useGlobalHeight 0 with ellipsoidHeight and height, useGlobalSpeed,
useGlobalHeadingParam 0 with its waypointHeadingParam, useGlobalTurnParam, gimbalPitchAngle.

waylines.wpml Folder: templateId, executeHeightMode (relativeToStartPoint or WGS84), waylineId,
distance (m) and duration (s, the legs at the speed plus every stop: what the sortie was sized with),
autoFlightSpeed; each Placemark: Point, index, executeHeight, waypointSpeed, waypointHeadingParam,
waypointTurnParam, and at a photo stop an actionGroup triggered on arrival (reachPoint): rotateYaw
(the shorter way), gimbalRotate (absolute pitch, gimbalHeadingYawBase north), hover (the stop's settle
wait), takePhoto (useGlobalPayloadLensIndex 0, fileSuffix the viewpoint id), hover (the shot hold): in
sequence, the stop of sgpg.route.stops. Waypoints closer than MIN_SPACING_M are merged (stands): a
further photo stop that close is taken from the same waypoint, its actions after the first's in the
same group.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
from lxml import etree

from sgpg.mission.waypoints import Stand, Waypoint, Waypoints, shorter_cw, stands

KML = "http://www.opengis.net/kml/2.2"
WPML = "http://www.dji.com/wpmz/1.0.6"
# DJI's waypoint missions refuse adjacent waypoints closer than 0.5 m (MSDK's waypoint mission check)
MIN_SPACING_M = 0.5
CREATE_TIME_MS = 1704067200000         # 2024-01-01T00:00:00Z, fixed like ZIP_DATE
NS = {None: KML, "wpml": WPML}
# (droneEnumValue, droneSubEnumValue, payloadEnumValue): M300 RTK 60 / M350 RTK 89 with a Zenmuse P1
# (payload 50 in DJI's payload list), Mavic 3 Enterprise 77-0 with its camera 66 (WPML common elements).
AIRCRAFT = {"m300": (60, 0, 50), "m350": (89, 0, 50), "m3e": (77, 0, 66)}
TURN_MODE = "toPointAndStopWithDiscontinuityCurvature"
ZIP_DATE = (2024, 1, 1, 0, 0, 0)       # fixed, so that the same plan gives the same bytes


def _w(parent, tag: str, text=None):
    el = etree.SubElement(parent, f"{{{WPML}}}{tag}")
    if text is not None:
        el.text = text if isinstance(text, str) else (f"{text:.6g}" if isinstance(text, float) else str(text))
    return el


def _mission_config(doc, speed: float, take_off_height: float, rth_height: float, aircraft: str) -> None:
    mc = _w(doc, "missionConfig")
    _w(mc, "flyToWaylineMode", "safely")
    _w(mc, "finishAction", "autoLand")
    _w(mc, "exitOnRCLost", "executeLostAction")
    _w(mc, "executeRCLostAction", "goBack")
    _w(mc, "takeOffSecurityHeight", f"{min(max(take_off_height, 2.0), 1500.0):.2f}")
    _w(mc, "globalTransitionalSpeed", f"{min(speed, 15.0):.2f}")
    _w(mc, "globalRTHHeight", f"{rth_height:.1f}")
    drone, sub, payload = AIRCRAFT[aircraft]
    d = _w(mc, "droneInfo")
    _w(d, "droneEnumValue", drone)
    _w(d, "droneSubEnumValue", sub)
    p = _w(mc, "payloadInfo")
    _w(p, "payloadEnumValue", payload)
    _w(p, "payloadPositionIndex", 0)


def _heading(parent, tag: str, w: Waypoint, nxt: Waypoint) -> None:
    hp = _w(parent, tag)
    _w(hp, "waypointHeadingMode", "smoothTransition")
    _w(hp, "waypointHeadingAngle", f"{w.yaw_deg:.2f}")
    _w(hp, "waypointPoiPoint", "0.000000,0.000000,0.000000")
    _w(hp, "waypointHeadingPathMode", "clockwise" if shorter_cw(w.yaw_deg, nxt.yaw_deg) else "counterClockwise")


def _action(group, aid: int, func: str, params: dict) -> None:
    a = _w(group, "action")
    _w(a, "actionId", aid)
    _w(a, "actionActuatorFunc", func)
    p = _w(a, "actionActuatorFuncParam")
    for k, v in params.items():
        _w(p, k, v)


def _shot_actions(g, aid: int, w: Waypoint, prev_yaw: float) -> int:
    """One photo stop's actions from id `aid`; returns the next id."""
    _action(g, aid, "rotateYaw", {"aircraftHeading": f"{w.yaw_deg:.2f}",
                                  "aircraftPathMode": "clockwise" if shorter_cw(prev_yaw, w.yaw_deg) else "counterClockwise"})
    _action(g, aid + 1, "gimbalRotate", {"gimbalHeadingYawBase": "north", "gimbalRotateMode": "absoluteAngle",
                                         "gimbalPitchRotateEnable": 1, "gimbalPitchRotateAngle": f"{w.pitch_deg:.2f}",
                                         "gimbalRollRotateEnable": 0, "gimbalRollRotateAngle": 0,
                                         "gimbalYawRotateEnable": 0, "gimbalYawRotateAngle": 0,
                                         "gimbalRotateTimeEnable": 0, "gimbalRotateTime": 0, "payloadPositionIndex": 0})
    aid += 2
    if w.stop.settle_s > 0:
        _action(g, aid, "hover", {"hoverTime": f"{w.stop.settle_s:.2f}"})
        aid += 1
    _action(g, aid, "takePhoto", {"payloadPositionIndex": 0, "fileSuffix": f"vp{w.viewpoint_id:05d}",
                                  "useGlobalPayloadLensIndex": 0})
    aid += 1
    if w.stop.shoot_s > 0:
        _action(g, aid, "hover", {"hoverTime": f"{w.stop.shoot_s:.2f}"})
        aid += 1
    return aid


def _actions(pm, group_id: int, index: int, st: Stand, prev_yaw: float) -> None:
    g = _w(pm, "actionGroup")
    _w(g, "actionGroupId", group_id)
    _w(g, "actionGroupStartIndex", index)
    _w(g, "actionGroupEndIndex", index)
    _w(g, "actionGroupMode", "sequence")
    _w(_w(g, "actionTrigger"), "actionTriggerType", "reachPoint")
    aid = 0
    for w in st.shots:
        aid = _shot_actions(g, aid, w, prev_yaw)
        prev_yaw = w.yaw_deg


def _point(parent, w: Waypoint) -> None:
    pm_pt = etree.SubElement(parent, f"{{{KML}}}Point")
    etree.SubElement(pm_pt, f"{{{KML}}}coordinates").text = f"{w.lon:.9f},{w.lat:.9f}"


class Heights:
    """The heights the two files write for the asked reference."""

    def __init__(self, wps: Waypoints):
        first = wps.points[0]
        self.absolute = wps.heights.ref != "takeoff"
        self.template_amsl = self.absolute and first.amsl is not None    # else relative (no geoid for EGM96)
        self.template_mode = "EGM96" if self.template_amsl else "relativeToStartPoint"
        self.execute_mode = "WGS84" if self.absolute else "relativeToStartPoint"

    def template(self, w: Waypoint) -> float:
        return w.amsl if self.template_amsl else w.rel

    def execute(self, w: Waypoint) -> float:
        return w.ellipsoidal if self.absolute else w.rel


def _template_folder(doc, wps: Waypoints, pts: list[Waypoint], speed: float, hm: Heights) -> None:
    f = etree.SubElement(doc, f"{{{KML}}}Folder")
    _w(f, "templateType", "waypoint")
    _w(f, "templateId", 0)
    cs = _w(f, "waylineCoordinateSysParam")
    _w(cs, "coordinateMode", "WGS84")
    _w(cs, "heightMode", hm.template_mode)
    _w(cs, "positioningType", "GPS")
    _w(f, "autoFlightSpeed", f"{speed:.2f}")
    _w(f, "globalHeight", f"{hm.template(wps.points[0]):.3f}")
    _w(f, "gimbalPitchMode", "usePointSetting")
    _heading(f, "globalWaypointHeadingParam", pts[0], pts[0])
    _w(f, "globalWaypointTurnMode", TURN_MODE)
    _w(f, "globalUseStraightLine", 1)
    for i, w in enumerate(pts):
        pm = etree.SubElement(f, f"{{{KML}}}Placemark")
        _point(pm, w)
        _w(pm, "index", i)
        _w(pm, "useGlobalHeight", 0)
        _w(pm, "ellipsoidHeight", f"{(w.ellipsoidal if w.ellipsoidal is not None else w.rel):.3f}")
        _w(pm, "height", f"{hm.template(w):.3f}")
        _w(pm, "useGlobalSpeed", 1)
        _w(pm, "useGlobalHeadingParam", 0)
        _heading(pm, "waypointHeadingParam", w, pts[min(i + 1, len(pts) - 1)])
        _w(pm, "useGlobalTurnParam", 1)
        _w(pm, "gimbalPitchAngle", f"{w.pitch_deg:.2f}")


def wayline_totals(sts: list[Stand], speed: float) -> tuple[float, float]:
    """(distance m, duration s) of a wayline: its legs, at the speed, and every photo stop."""
    xyz = np.array([st.w.enu for st in sts], float)
    dist = float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())
    return dist, dist / speed + sum(w.stop.total_s for st in sts for w in st.shots)


def _waylines_folder(doc, sts: list[Stand], speed: float, hm: Heights) -> None:
    f = etree.SubElement(doc, f"{{{KML}}}Folder")
    _w(f, "templateId", 0)
    _w(f, "executeHeightMode", hm.execute_mode)
    _w(f, "waylineId", 0)
    dist, dur = wayline_totals(sts, speed)
    _w(f, "distance", f"{dist:.2f}")
    _w(f, "duration", f"{dur:.2f}")
    _w(f, "autoFlightSpeed", f"{speed:.2f}")
    pts, group = [st.w for st in sts], 0
    prev_yaw = pts[0].yaw_deg
    for i, (w, st) in enumerate(zip(pts, sts)):
        pm = etree.SubElement(f, f"{{{KML}}}Placemark")
        _point(pm, w)
        _w(pm, "index", i)
        _w(pm, "executeHeight", f"{hm.execute(w):.3f}")
        _w(pm, "waypointSpeed", f"{speed:.2f}")
        _heading(pm, "waypointHeadingParam", w, pts[min(i + 1, len(pts) - 1)])
        tp = _w(pm, "waypointTurnParam")
        _w(tp, "waypointTurnMode", TURN_MODE)
        _w(tp, "waypointTurnDampingDist", 0)
        if st.shots:
            _actions(pm, group, i, st, prev_yaw)
            prev_yaw = st.shots[-1].yaw_deg
            group += 1
        else:
            prev_yaw = w.yaw_deg


def wpml_documents(wps: Waypoints, speed: float, rth_height: float, aircraft: str,
                   note: str) -> tuple[bytes, bytes]:
    """(template.kml, waylines.wpml) bytes."""
    hm = Heights(wps)
    sts = stands(wps, MIN_SPACING_M)
    out = []
    for template in (True, False):
        root = etree.Element(f"{{{KML}}}kml", nsmap=NS)
        doc = etree.SubElement(root, f"{{{KML}}}Document")
        doc.append(etree.Comment(f" {note} "))
        if template:
            _w(doc, "author", "sgpg")
            _w(doc, "createTime", CREATE_TIME_MS)
            _w(doc, "updateTime", CREATE_TIME_MS)
        _mission_config(doc, speed, wps.points[0].rel, rth_height, aircraft)
        (_template_folder(doc, wps, [st.w for st in sts], speed, hm) if template
         else _waylines_folder(doc, sts, speed, hm))
        out.append(etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True))
    return out[0], out[1]


def write_wpml(wps: Waypoints, path: Path, speed: float, rth_height: float, aircraft: str,
               note: str) -> int:
    """Write one .kmz (through a temporary file); returns its number of waypoints."""
    template, waylines = wpml_documents(wps, speed, rth_height, aircraft, note)
    tmp = Path(path).with_suffix(".kmz.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, text in (("wpmz/template.kml", template), ("wpmz/waylines.wpml", waylines)):
            # a ZipInfo is stored uncompressed unless told: deflate each entry (a town sortie 1.2 MB -> a tenth)
            z.writestr(zipfile.ZipInfo(name, date_time=ZIP_DATE), text, compress_type=zipfile.ZIP_DEFLATED)
    tmp.replace(path)
    return len(stands(wps, MIN_SPACING_M))
