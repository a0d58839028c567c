"""DJI WPML mission (.kmz): a zip holding wpmz/template.kml and wpmz/waylines.wpml (WPML 1.0.2).

Each photo stop is a Placemark with an action group triggered on arrival: rotateYaw (aircraft
heading), gimbalRotate (absolute pitch) and takePhoto; detour points are Placemarks without
actions. Heights are relative to the start point. Drone: M300 RTK (droneEnumValue 60); payload:
Zenmuse P1 (payloadEnumValue 50), as in DJI's WPML reference tables.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from lxml import etree

from sgpg.export.waypoints import Item

KML = "http://www.opengis.net/kml/2.2"
WPML = "http://www.dji.com/wpmz/1.0.2"
NS = {None: KML, "wpml": WPML}


def _w(parent, tag: str, text=None):
    el = etree.SubElement(parent, f"{{{WPML}}}{tag}")
    if text is not None:
        el.text = str(text)
    return el


def _mission_config(doc, speed: float, take_off_height: float) -> None:
    mc = _w(doc, "missionConfig")
    _w(mc, "flyToWaylineMode", "safely")
    _w(mc, "finishAction", "goHome")
    _w(mc, "exitOnRCLost", "executeLostAction")
    _w(mc, "executeRCLostAction", "goBack")
    _w(mc, "takeOffSecurityHeight", f"{take_off_height:.1f}")
    _w(mc, "globalTransitionalSpeed", speed)
    drone = _w(mc, "droneInfo")
    _w(drone, "droneEnumValue", 60)
    _w(drone, "droneSubEnumValue", 0)
    payload = _w(mc, "payloadInfo")
    _w(payload, "payloadEnumValue", 50)
    _w(payload, "payloadPositionIndex", 0)


def _action(group, aid: int, func: str, params: dict) -> None:
    a = _w(group, "action")
    _w(a, "actionId", aid)
    _w(a, "actionActuatorFunc", func)
    p = _w(a, "actionActuatorFuncParam")
    for k, v in params.items():
        _w(p, k, v)


def _placemark(folder, index: int, it: Item, speed: float, with_actions: bool, prev_yaw: float):
    pm = etree.SubElement(folder, f"{{{KML}}}Placemark")
    pt = etree.SubElement(pm, f"{{{KML}}}Point")
    etree.SubElement(pt, f"{{{KML}}}coordinates").text = f"{it.lon:.9f},{it.lat:.9f}"
    _w(pm, "index", index)
    _w(pm, "executeHeight", f"{it.rel_alt:.3f}")
    _w(pm, "waypointSpeed", speed)
    hp = _w(pm, "waypointHeadingParam")
    _w(hp, "waypointHeadingMode", "smoothTransition")
    _w(hp, "waypointHeadingAngle", f"{it.yaw_deg:.3f}")
    _w(hp, "waypointPoiPoint", "0.000000,0.000000,0.000000")
    _w(hp, "waypointHeadingPathMode", "followBadArc")
    tp = _w(pm, "waypointTurnParam")
    _w(tp, "waypointTurnMode", "toPointAndStopWithDiscontinuityCurvature")
    _w(tp, "waypointTurnDampingDist", 0)
    if with_actions:
        g = _w(pm, "actionGroup")
        _w(g, "actionGroupId", index)
        _w(g, "actionGroupStartIndex", index)
        _w(g, "actionGroupEndIndex", index)
        _w(g, "actionGroupMode", "sequence")
        trig = _w(g, "actionTrigger")
        _w(trig, "actionTriggerType", "reachPoint")
        turn = (it.yaw_deg - prev_yaw + 540.0) % 360.0 - 180.0
        _action(g, 0, "rotateYaw", {"aircraftHeading": f"{it.yaw_deg:.3f}",
                                    "aircraftPathMode": "clockwise" if turn >= 0 else "counterClockwise"})
        _action(g, 1, "gimbalRotate", {"gimbalHeadingYawBase": "aircraft", "gimbalRotateMode": "absoluteAngle",
                                       "gimbalPitchRotateEnable": 1, "gimbalPitchRotateAngle": f"{it.pitch_deg:.3f}",
                                       "gimbalRollRotateEnable": 0, "gimbalRollRotateAngle": 0,
                                       "gimbalYawRotateEnable": 0, "gimbalYawRotateAngle": 0,
                                       "gimbalRotateTimeEnable": 0, "gimbalRotateTime": 0, "payloadPositionIndex": 0})
        _action(g, 2, "takePhoto", {"fileSuffix": f"vp{it.viewpoint_id:05d}", "payloadPositionIndex": 0})
    return pm


def _document(items: list[Item], speed: float, template: bool) -> bytes:
    root = etree.Element(f"{{{KML}}}kml", nsmap=NS)
    doc = etree.SubElement(root, f"{{{KML}}}Document")
    if template:
        _w(doc, "author", "sgpg")
    _mission_config(doc, speed, max(items[0].rel_alt, 2.0) if items else 20.0)
    folder = etree.SubElement(doc, f"{{{KML}}}Folder")
    _w(folder, "templateId", 0)
    if template:
        _w(folder, "templateType", "waypoint")
        _w(folder, "waylineCoordinateSysParam")
        _w(folder.find(f"{{{WPML}}}waylineCoordinateSysParam"), "coordinateMode", "WGS84")
        _w(folder.find(f"{{{WPML}}}waylineCoordinateSysParam"), "heightMode", "relativeToStartPoint")
    else:
        _w(folder, "executeHeightMode", "relativeToStartPoint")
        _w(folder, "waylineId", 0)
    _w(folder, "autoFlightSpeed", speed)
    prev = 0.0
    for i, it in enumerate(items):
        _placemark(folder, i, it, speed, it.photo and not template, prev)
        prev = it.yaw_deg
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def write_wpml(items: list[Item], path: Path, speed: float) -> None:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr(zipfile.ZipInfo("wpmz/template.kml", date_time=(2024, 1, 1, 0, 0, 0)), _document(items, speed, True))
        z.writestr(zipfile.ZipInfo("wpmz/waylines.wpml", date_time=(2024, 1, 1, 0, 0, 0)), _document(items, speed, False))
