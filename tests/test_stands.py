"""Waypoints closer than a client's minimum spacing: merged the same way for WPML and Litchi (stands), every
shot kept, its stop's waits kept."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from lxml import etree

from sgpg.mission.heights import Heights
from sgpg.mission.litchi import litchi_rows
from sgpg.mission.waypoints import Waypoints, stands, waypoints
from sgpg.mission.wpml import MIN_SPACING_M, write_wpml
from sgpg.route.energy import UAVParams
from sgpg.route.flightpath import FlightPath

ORIGIN = (47.0, 8.0, 400.0)


def _wps(points, photo, yaw=None) -> Waypoints:
    pts = np.asarray(points, float)
    n = len(pts)
    yaw = np.zeros(n) if yaw is None else np.asarray(yaw, float)
    fp = FlightPath(pts, yaw, np.full(n, -30.0), np.asarray(photo, bool),
                    np.where(photo, np.arange(n), -1))
    return waypoints(fp, ORIGIN, Heights("takeoff", 400.0, "ellipsoidal", None), UAVParams())


def test_close_stops_share_a_waypoint_and_keep_every_shot():
    wps = _wps([[0, 0, 10], [5, 0, 10], [5.2, 0, 10], [5.3, 0.1, 10], [9, 0, 10], [9.1, 0, 10], [0, 0, 10]],
               [False, True, True, True, False, True, False], yaw=[0, 0, 90, 180, 0, 0, 0])
    st = stands(wps, 0.5)
    assert [len(s.shots) for s in st] == [0, 3, 1, 0]            # the pass-through at 9 m gives way to the stop
    assert st[0].w is wps.points[0] and st[-1].w is wps.points[-1]   # the hover point kept at both ends
    assert sum(len(s.shots) for s in st) == wps.photos
    assert [len(s.shots) for s in stands(wps, 0.5, max_shots=2)] == [0, 2, 1, 1, 0]


def test_wpml_merges_to_its_spacing_with_the_stop_in_sequence(tmp_path):
    wps = _wps([[0, 0, 10], [5, 0, 10], [5.03, 0, 10], [9, 0, 10], [0, 0, 10]], [False, True, True, True, False],
               yaw=[0, 0, 90, 90, 0])
    n = write_wpml(wps, tmp_path / "m.kmz", 5.0, 30.0, "m300", "test")
    assert n == 4
    with zipfile.ZipFile(tmp_path / "m.kmz") as z:
        root = etree.fromstring(z.read("wpmz/waylines.wpml"))
    ns = {"k": "http://www.opengis.net/kml/2.2", "wpml": "http://www.dji.com/wpmz/1.0.6"}
    pms = root.findall("k:Document/k:Folder/k:Placemark", ns)
    assert len(pms) == 4
    funcs = [[a.text for a in pm.iter(f"{{{ns['wpml']}}}actionActuatorFunc")] for pm in pms]
    one = ["rotateYaw", "gimbalRotate", "hover", "takePhoto", "hover"]
    assert funcs == [[], one + one, one, []]
    coords = [[float(v) for v in pm.findtext("k:Point/k:coordinates", namespaces=ns).split(",")] for pm in pms]
    gaps = np.diff(np.array(coords), axis=0) * [np.cos(np.radians(47.0)) * 111320, 111320]
    assert np.linalg.norm(gaps, axis=1).min() >= MIN_SPACING_M
    # the wayline's duration: the legs at 5 m/s plus the three stops as sized
    dur = float(root.findtext(".//wpml:duration", namespaces=ns))
    stops = sum(w.stop.total_s for w in wps.points if w.photo)
    assert dur == pytest.approx(18.0 / 5.0 + stops, abs=0.05)


def test_litchi_merges_within_its_action_limit():
    wps = _wps([[0, 0, 10]] + [[5 + 0.1 * k, 0, 10] for k in range(4)] + [[0, 0, 10]],
               [False, True, True, True, True, False])
    rows = litchi_rows(wps)
    assert [len(r.actions) for r in rows] == [0, 15, 5, 0]       # three shots of five actions, then a new row
