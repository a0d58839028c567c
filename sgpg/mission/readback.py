"""Mission files read back as their client would fly them: the waypoints in order, at the heights
written, as local ENU points (straight lines between them are the flight: every export stops at
every waypoint and flies straight). Used to check what was written (sgpg.mission) and by the tests.
"""

from __future__ import annotations

import csv
import json
import zipfile
from pathlib import Path

import numpy as np
from lxml import etree

from sgpg.errors import InputError
from sgpg.mission.geodesy import geodetic_to_enu
from sgpg.mission.heights import Heights

KML_NS = "http://www.opengis.net/kml/2.2"


def wpml_namespaces(root) -> dict:
    """The kml and wpml prefixes of a WPML document, its wpmz version whichever it is (1.0.2 to 1.0.6)."""
    wpml = root.nsmap.get("wpml")
    if not wpml or not wpml.startswith("http://www.dji.com/wpmz/"):
        raise InputError(f"not a DJI WPML document (wpml namespace {wpml!r})")
    return {"kml": KML_NS, "wpml": wpml}


def to_enu(lat, lon, values, kind: str, heights: Heights, origin) -> np.ndarray:
    """(n, 3) ENU of positions whose heights are `kind`: takeoff | ellipsoid | amsl."""
    lat, lon, v = (np.asarray(a, float) for a in (lat, lon, values))
    if kind == "takeoff":
        h = v + heights.takeoff_h
    elif kind == "ellipsoid":
        h = v if heights.datum == "ellipsoidal" else v - heights.geoid(lat, lon)
    elif kind == "amsl":
        h = v if heights.datum == "amsl" else v + heights.geoid(lat, lon)
    else:
        raise InputError(f"unknown height kind {kind!r}")
    return geodetic_to_enu(np.c_[lat, lon, h], origin)


def read_qgc(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """(lat, lon, height, kind) of the NAV_WAYPOINT items of a .plan."""
    items = json.loads(Path(path).read_text())["mission"]["items"]
    wp = [it for it in items if it["command"] == 16]
    frames = {it["frame"] for it in wp}
    if len(frames) != 1 or frames - {0, 3}:
        raise InputError(f"{path}: waypoints in frames {sorted(frames)}, expected one of 0 (AMSL) or 3 (relative)")
    kind = "amsl" if frames == {0} else "takeoff"
    p = np.array([it["params"][4:7] for it in wp], float)
    return p[:, 0], p[:, 1], p[:, 2], kind


def read_litchi(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if any(r["altitudemode"] != "0" for r in rows):
        raise InputError(f"{path}: altitudemode other than 0 (above take-off)")
    p = np.array([[float(r["latitude"]), float(r["longitude"]), float(r["altitude(m)"])] for r in rows])
    return p[:, 0], p[:, 1], p[:, 2], "takeoff"


def read_wpml(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """The executable wayline (waylines.wpml) of a .kmz."""
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read("wpmz/waylines.wpml"))
    WPML_NS = wpml_namespaces(root)
    folder = root.find("kml:Document/kml:Folder", WPML_NS)
    mode = folder.findtext("wpml:executeHeightMode", namespaces=WPML_NS)
    kind = {"relativeToStartPoint": "takeoff", "WGS84": "ellipsoid"}[mode]
    out = []
    for pm in folder.findall("kml:Placemark", WPML_NS):
        lon, lat = (float(v) for v in pm.findtext("kml:Point/kml:coordinates", namespaces=WPML_NS).strip().split(",")[:2])
        out.append([lat, lon, float(pm.findtext("wpml:executeHeight", namespaces=WPML_NS))])
    p = np.array(out)
    return p[:, 0], p[:, 1], p[:, 2], kind


def read_geojson(path: Path) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, str]]:
    """One (lat, lon, height, kind) per sortie LineString."""
    doc = json.loads(Path(path).read_text())
    kind = "ellipsoid" if doc.get("height_reference", "").startswith("WGS84") else "takeoff"
    out = []
    for f in doc["features"]:
        if f["geometry"]["type"] == "LineString":
            c = np.array(f["geometry"]["coordinates"], float)
            out.append((c[:, 1], c[:, 0], c[:, 2], kind))
    return out


READERS = {".plan": read_qgc, ".csv": read_litchi, ".kmz": read_wpml}


def read_polylines(path: Path, heights: Heights, origin) -> list[np.ndarray]:
    """The ENU polylines one mission file flies (one per sortie for GeoJSON)."""
    path = Path(path)
    if path.suffix == ".geojson":
        parsed = read_geojson(path)
    else:
        parsed = [READERS[path.suffix](path)]
    return [to_enu(lat, lon, h, kind, heights, origin) for lat, lon, h, kind in parsed]
