"""Mission files against their clients' specifications: sorties cut by the battery, Litchi's column
layout and turns, DJI WPML's required elements, QGC items through MAVSDK's own importer, heights,
and the clearance of every file's flown polyline to the ground truth."""

from __future__ import annotations

import csv
import json
import struct
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from sgpg.contract.records import PlanRecord, SceneRecord
from sgpg.errors import InputError
from sgpg.geometry.raycast import Raycaster
from sgpg.mission import export_plan
from sgpg.mission.config import MissionConfig
from sgpg.mission.geodesy import geodetic_to_enu
from sgpg.mission.heights import geoid_height, resolve_heights
from sgpg.mission.readback import read_polylines
from sgpg.mission.waypoints import wrap180
from sgpg.route.clearance import polyline_clearance
from sgpg.route.sorties import BatteryConfig

# Litchi Mission Hub's CSV columns, in order (its import/export format)
LITCHI_COLUMNS = (["latitude", "longitude", "altitude(m)", "heading(deg)", "curvesize(m)", "rotationdir", "gimbalmode",
                   "gimbalpitchangle"]
                  + [f"{kind}{k}" for k in range(1, 16) for kind in ("actiontype", "actionparam")]
                  + ["altitudemode", "speed(m/s)", "poi_latitude", "poi_longitude", "poi_altitude(m)",
                     "poi_altitudemode", "photo_timeinterval", "photo_distinterval"])

NS = {"k": "http://www.opengis.net/kml/2.2", "wpml": "http://www.dji.com/wpmz/1.0.6"}
# Elements DJI's WPML reference marks required (for a waypoint template flown by an M300 RTK), by parent.
WPML_REQUIRED = {
    "missionConfig": ["flyToWaylineMode", "finishAction", "exitOnRCLost", "executeRCLostAction",
                      "takeOffSecurityHeight", "globalTransitionalSpeed", "globalRTHHeight", "droneInfo", "payloadInfo"],
    "droneInfo": ["droneEnumValue"],
    "payloadInfo": ["payloadEnumValue", "payloadPositionIndex"],
    "template/Folder": ["templateType", "templateId", "waylineCoordinateSysParam", "autoFlightSpeed", "globalHeight",
                        "gimbalPitchMode", "globalWaypointHeadingParam", "globalWaypointTurnMode"],
    "waylineCoordinateSysParam": ["coordinateMode", "heightMode"],
    "template/Placemark": ["index", "useGlobalHeight", "ellipsoidHeight", "height", "useGlobalSpeed",
                           "useGlobalHeadingParam", "waypointHeadingParam", "useGlobalTurnParam", "gimbalPitchAngle"],
    "waypointHeadingParam": ["waypointHeadingMode", "waypointHeadingAngle", "waypointHeadingPathMode"],
    "waylines/Folder": ["templateId", "executeHeightMode", "waylineId", "autoFlightSpeed"],
    "waylines/Placemark": ["index", "executeHeight", "waypointSpeed", "waypointHeadingParam", "waypointTurnParam"],
    "waypointTurnParam": ["waypointTurnMode"],
    "actionGroup": ["actionGroupId", "actionGroupStartIndex", "actionGroupEndIndex", "actionGroupMode",
                    "actionTrigger", "action"],
    "action": ["actionId", "actionActuatorFunc", "actionActuatorFuncParam"],
    "rotateYaw": ["aircraftHeading", "aircraftPathMode"],
    "gimbalRotate": ["payloadPositionIndex", "gimbalHeadingYawBase", "gimbalRotateMode", "gimbalPitchRotateEnable",
                     "gimbalPitchRotateAngle", "gimbalRollRotateEnable", "gimbalRollRotateAngle",
                     "gimbalYawRotateEnable", "gimbalYawRotateAngle", "gimbalRotateTimeEnable", "gimbalRotateTime"],
    "hover": ["hoverTime"],
    "takePhoto": ["payloadPositionIndex", "useGlobalPayloadLensIndex"],
}
WPML_ENUMS = {"flyToWaylineMode": {"safely", "pointToPoint"},
              "finishAction": {"goHome", "noAction", "autoLand", "gotoFirstWaypoint"},
              "exitOnRCLost": {"goContinue", "executeLostAction"}, "executeRCLostAction": {"goBack", "landing", "hover"},
              "droneEnumValue": {"89", "60", "67", "77", "91"}, "templateType": {"waypoint"},
              "coordinateMode": {"WGS84"}, "heightMode": {"EGM96", "relativeToStartPoint", "aboveGroundLevel"},
              "executeHeightMode": {"WGS84", "relativeToStartPoint"}, "gimbalPitchMode": {"manual", "usePointSetting"},
              "waypointHeadingMode": {"followWayline", "manually", "fixed", "smoothTransition", "towardPOI"},
              "waypointHeadingPathMode": {"clockwise", "counterClockwise", "followBadArc"},
              "waypointTurnMode": {"coordinateTurn", "toPointAndStopWithDiscontinuityCurvature",
                                   "toPointAndStopWithContinuityCurvature", "toPointAndPassWithContinuityCurvature"},
              "globalWaypointTurnMode": {"coordinateTurn", "toPointAndStopWithDiscontinuityCurvature",
                                         "toPointAndStopWithContinuityCurvature", "toPointAndPassWithContinuityCurvature"},
              "actionGroupMode": {"sequence"}, "actionTriggerType": {"reachPoint"},
              "gimbalHeadingYawBase": {"north"}, "gimbalRotateMode": {"relativeAngle", "absoluteAngle"},
              "aircraftPathMode": {"clockwise", "counterClockwise"}}


@pytest.fixture(scope="module")
def sortie_plan(mini_scene):
    """mini on a 60 Wh battery (several sorties), exported with a 12-waypoint Litchi limit."""
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig
    from sgpg.route.solver import RouteConfig

    cfg = PlanConfig(GeometryConfig(0.03), route=RouteConfig(iterations=10),
                     battery=BatteryConfig(capacity_wh=60.0))
    return plan(mini_scene, cfg)


@pytest.fixture(scope="module")
def exported(sortie_plan, mini_scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("mission")
    scene = SceneRecord.from_folder(mini_scene)
    index = export_plan(sortie_plan.record, scene, sortie_plan.site, sortie_plan.config,
                        MissionConfig(litchi_max_waypoints=12), out)
    return out, index, scene


def _files(index, client):
    return [f for f in index["files"] if f["client"].startswith(client)]


def test_sorties_cover_the_route_within_the_budget(sortie_plan):
    rec = sortie_plan.record
    assert len(rec.sorties) >= 3
    assert [s.route_start for s in rec.sorties[1:]] == [s.route_end for s in rec.sorties[:-1]]
    assert rec.sorties[0].route_start == 0 and rec.sorties[-1].route_end == len(rec.route)
    assert all(s.energy_j <= s.budget_j for s in rec.sorties)
    assert rec.sorties[0].budget_j == pytest.approx(60.0 * 3600 * 0.75)
    # a sortie boundary flies through the hover point: the whole flight is still one checked polyline
    back = PlanRecord.from_dict(json.loads(json.dumps(rec.to_dict(), default=lambda a: np.asarray(a).tolist())))
    assert len(back.sorties) == len(rec.sorties)
    for s in rec.sorties[1:]:
        assert np.any(np.all(np.isclose(rec.legs[s.route_start], rec.home), axis=1))


def test_tampered_sorties_are_refused(sortie_plan):
    doc = json.loads(json.dumps(sortie_plan.record.to_dict(), default=lambda a: np.asarray(a).tolist()))
    doc["sorties"][1]["route_start"] += 1
    with pytest.raises(InputError, match="route_start"):
        PlanRecord.from_dict(doc)
    doc = json.loads(json.dumps(sortie_plan.record.to_dict(), default=lambda a: np.asarray(a).tolist()))
    doc["sorties"][1]["transit_in"] = []
    with pytest.raises(InputError, match="transit"):
        PlanRecord.from_dict(doc)


def test_one_battery_plan_is_one_sortie(mini_plan):
    result, _ = mini_plan
    assert len(result.record.sorties) == 1
    s = result.record.sorties[0]
    assert (s.route_start, s.route_end) == (0, len(result.record.route))


def test_battery_too_small_is_refused(mini_scene):
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig

    with pytest.raises(InputError, match="battery is too small"):
        plan(mini_scene, PlanConfig(GeometryConfig(0.03), battery=BatteryConfig(capacity_wh=0.5)))
    with pytest.raises(InputError, match="reserve"):
        BatteryConfig(reserve=1.0)


def test_bad_mission_options_are_refused():
    with pytest.raises(InputError, match="altitude reference"):
        MissionConfig(altitude_ref="agl")
    with pytest.raises(InputError, match="at least 2"):
        MissionConfig(litchi_max_waypoints=1)


def test_every_photo_is_exported_in_route_order(exported, sortie_plan):
    out, index, scene = exported
    rec = sortie_plan.record
    route = [rec.viewpoint(i) for i in rec.route]
    for client in ("qgc-px4", "qgc-ardupilot", "dji", "litchi"):
        files = _files(index, client)
        assert sum(f["photos"] for f in files) == len(route), client
    for f in _files(index, "dji"):
        with zipfile.ZipFile(out / f["file"]) as z:
            root = etree.fromstring(z.read("wpmz/waylines.wpml"))
        names = [t.text for t in root.iterfind(".//wpml:fileSuffix", NS)]
        ids = [int(n[2:]) for n in names]
        assert ids == [v.id for v in route[:len(ids)]]
        route = route[len(ids):]
    assert route == []


def test_litchi_files_follow_the_column_layout_and_limit(exported):
    out, index, _ = exported
    files = _files(index, "litchi")
    assert any(f["parts"] > 1 for f in files)             # the 12-waypoint limit split a sortie
    for f in files:
        with open(out / f["file"], newline="") as fh:
            rows = list(csv.reader(fh))
        assert rows[0] == LITCHI_COLUMNS and len(LITCHI_COLUMNS) == 46
        body = rows[1:]
        assert 2 <= len(body) <= 12
        assert all(len(r) == 46 for r in body)
        pos = geodetic_to_enu(np.array([[float(r[0]), float(r[1]), 0.0] for r in body]), (float(body[0][0]),
                                                                                           float(body[0][1]), 0.0))
        heights = np.array([float(r[2]) for r in body])
        gaps = np.linalg.norm(np.diff(np.c_[pos[:, :2], heights], axis=0), axis=1)
        assert gaps.min() >= 0.6                          # Litchi's smallest waypoint spacing
        for r, nxt in zip(body, body[1:]):                 # the shorter way round, every turn
            turn = wrap180(float(nxt[3]) - float(r[3]))
            if abs(abs(turn) - 180) > 1e-6 and "4" not in r[8:38:2]:
                assert r[5] == ("0" if turn >= 0 else "1")


def test_wpml_files_have_the_specs_required_elements(exported):
    out, index, _ = exported
    for f in _files(index, "dji"):
        with zipfile.ZipFile(out / f["file"]) as z:
            assert sorted(z.namelist()) == ["wpmz/template.kml", "wpmz/waylines.wpml"]
            docs = {n: etree.fromstring(z.read(f"wpmz/{n}")) for n in ("template.kml", "waylines.wpml")}
        for name, root in docs.items():
            kind = name.split(".")[0]
            doc = root.find("k:Document", NS)
            _require(doc.find("wpml:missionConfig", NS), "missionConfig")
            _require(doc.find(".//wpml:droneInfo", NS), "droneInfo")
            _require(doc.find(".//wpml:payloadInfo", NS), "payloadInfo")
            folder = doc.find("k:Folder", NS)
            _require(folder, f"{kind}/Folder")
            pms = folder.findall("k:Placemark", NS)
            assert [int(p.findtext("wpml:index", namespaces=NS)) for p in pms] == list(range(len(pms)))
            for pm in pms:
                _require(pm, f"{kind}/Placemark")
                assert len(pm.findtext("k:Point/k:coordinates", namespaces=NS).split(",")) == 2
            for el in root.iter(etree.Element):
                tag = etree.QName(el).localname
                if tag == "globalWaypointHeadingParam":
                    _require(el, "waypointHeadingParam")
                elif tag in WPML_REQUIRED and tag != "missionConfig":
                    _require(el, tag)
                if tag in WPML_ENUMS:
                    assert el.text in WPML_ENUMS[tag], (tag, el.text)
            for a in root.iterfind(".//wpml:action", NS):
                func = a.findtext("wpml:actionActuatorFunc", namespaces=NS)
                _require(a.find("wpml:actionActuatorFuncParam", NS), func)
            if kind == "template":
                _require(folder.find("wpml:waylineCoordinateSysParam", NS), "waylineCoordinateSysParam")
        rth = float(docs["waylines.wpml"].findtext(".//wpml:globalRTHHeight", namespaces=NS))
        assert rth >= 20


def _require(el, parent: str) -> None:
    assert el is not None, parent
    have = {etree.QName(c).localname for c in el}
    missing = [t for t in WPML_REQUIRED[parent] if t not in have]
    assert not missing, f"{parent} lacks {missing}"


def test_qgc_plan_states_frames_gimbal_and_delay(exported):
    out, index, _ = exported
    for f in _files(index, "qgc"):
        items = json.loads((out / f["file"]).read_text())["mission"]["items"]
        assert items[0]["command"] == 22 and items[-1]["command"] == 21
        cmds = [it["command"] for it in items]
        assert (115 in cmds) == (f["client"] == "qgc-ardupilot")
        settle = sortie_plan_uav().settle_s
        for k, it in enumerate(items):
            if it["command"] == 2000:
                # the stop in the order the firmware finishes it before the shutter (sgpg.route.stops)
                ardu = f["client"] == "qgc-ardupilot"
                before = [x["command"] for x in items[k - (4 if ardu else 3):k]]
                assert before == ([16, 115, 1000, 93] if ardu else [16, 1000, 93])
                assert items[k - 1]["params"][0] >= settle                                      # the settle wait
                assert items[k + 1]["command"] == 93 and items[k + 1]["params"][0] > 0         # the shot hold
                assert items[k - 2]["command"] == 1000 and items[k - 2]["params"][4] == 12     # earth-frame pitch
                if ardu:
                    assert items[k - 3]["params"][1] == sortie_plan_uav().yaw_rate_dps          # the sized yaw rate
            if it["command"] in (16, 21, 22):
                assert it["frame"] == 3 and it["AltitudeMode"] == 1
        assert json.loads((out / f["file"]).read_text())["sgpg"]["heights"] == "above the take-off point"


def sortie_plan_uav():
    from sgpg.route.energy import UAVParams

    return UAVParams()


def test_every_exported_polyline_clears_the_ground_truth(exported, sortie_plan, mini_scene):
    out, index, scene = exported
    gt = Raycaster(_load_gt(mini_scene))
    heights = resolve_heights("takeoff", scene, _takeoff_h(scene, sortie_plan.record), "none.tif")
    worst = np.inf
    for f in index["files"]:
        for line in read_polylines(out / f["file"], heights, scene.origin):
            d, _ = polyline_clearance(gt, line)
            worst = min(worst, d)
    assert worst >= 1.5


def _load_gt(scene_dir: Path):
    import trimesh

    return trimesh.load(scene_dir / "gt_mesh.obj", force="mesh", process=False)


def _takeoff_h(scene, record) -> float:
    from sgpg.mission import takeoff_height

    return takeoff_height(record, scene)


def _gtx(path: Path, value: float) -> None:
    """A constant geoid grid in NOAA's GTX format (big-endian header and float32 rows)."""
    rows, cols = 4, 4
    head = struct.pack(">4d2i", -90.0, 0.0, 60.0, 120.0, rows, cols)
    path.write_bytes(head + struct.pack(f">{rows * cols}f", *([value] * rows * cols)))


def test_amsl_heights_need_a_geoid_and_use_it(exported, sortie_plan, mini_scene, tmp_path):
    _, _, scene = exported
    with pytest.raises(InputError, match="geoid"):
        resolve_heights("amsl", scene, 0.0, "no_such_grid.tif")
    grid = tmp_path / "flat47.gtx"
    _gtx(grid, 47.0)
    assert geoid_height(str(grid))(np.array([scene.origin[0]]), np.array([scene.origin[1]]))[0] == pytest.approx(47.0)
    out = tmp_path / "amsl"
    out.mkdir()
    index = export_plan(sortie_plan.record, scene, sortie_plan.site, sortie_plan.config,
                        MissionConfig(altitude_ref="amsl", geoid_grid=str(grid)), out)
    qgc = json.loads((out / _files(index, "qgc-px4")[0]["file"]).read_text())["mission"]["items"]
    wp = next(it for it in qgc if it["command"] == 16)
    assert wp["frame"] == 0 and wp["AltitudeMode"] == 2
    home_h = _takeoff_h(scene, sortie_plan.record)
    rel = float(sortie_plan.record.home[2]) - scene.ground_z
    assert wp["params"][6] == pytest.approx(home_h + rel - 47.0, abs=0.02)
    with zipfile.ZipFile(out / _files(index, "dji")[0]["file"]) as z:
        waylines = etree.fromstring(z.read("wpmz/waylines.wpml"))
        template = etree.fromstring(z.read("wpmz/template.kml"))
    assert waylines.findtext(".//wpml:executeHeightMode", namespaces=NS) == "WGS84"
    assert template.findtext(".//wpml:heightMode", namespaces=NS) == "EGM96"
    h_exec = float(waylines.findtext(".//k:Placemark/wpml:executeHeight", namespaces=NS))
    h_tmpl = float(template.findtext(".//k:Placemark/wpml:height", namespaces=NS))
    assert h_exec - h_tmpl == pytest.approx(47.0, abs=1e-3)
    assert index["files"][-1]["min_clearance_to_proxy_m"] >= 2.0 - 0.05       # read back through the geoid


def test_ellipsoid_heights_need_a_known_origin_datum(exported):
    _, _, scene = exported
    raw = dict(scene.raw)
    raw["origin"] = dict(raw["origin"], height_reference="unknown (no vertical datum)")
    unknown = replace(scene, raw=raw)
    with pytest.raises(InputError, match="no known reference"):
        resolve_heights("ellipsoid", unknown, 0.0, "none.tif")


@pytest.mark.slow
def test_mavsdk_imports_every_qgc_item_and_uploads_it(exported):
    """MAVSDK's QGroundControl importer reads every item as written, and a MAVSDK autopilot on
    loopback accepts the upload."""
    import socket
    import threading

    import mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw
    from mavsdk.plugins.mission_raw_server import MissionRawServer

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ap = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT))
    assert int(ap.add_any_connection(f"udpout://127.0.0.1:{port}")) == 0
    server = MissionRawServer(ap.server_component())
    got, done = {}, threading.Event()
    server.subscribe_incoming_mission(lambda r, plan, ud: (got.update(n=len(plan.mission_items), r=r), done.set()))
    gcs = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    assert int(gcs.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
    system = gcs.first_autopilot(10.0)
    if system is None:
        pytest.skip("MAVSDK's loopback autopilot did not start here")
    raw = MissionRaw(system)
    out, index, _ = exported
    for f in _files(index, "qgc"):
        written = json.loads((out / f["file"]).read_text())["mission"]["items"]
        items = raw.import_qgroundcontrol_mission(str(out / f["file"])).mission_items
        assert len(items) == len(written) == f["items"]
        for k, (it, w) in enumerate(zip(items, written)):
            _same_item(it, w, k)
    done.clear()
    raw.upload_mission(items)
    assert done.wait(10.0) and got["n"] == len(items)


def _same_item(it, w: dict, k: int) -> None:
    p = [np.nan if v is None else float(v) for v in w["params"]]
    assert (it.seq, it.command, it.frame, bool(it.autocontinue)) == (k, w["command"], w["frame"], w["autoContinue"])
    np.testing.assert_allclose([it.param1, it.param2, it.param3, it.param4], p[:4], atol=1e-4, equal_nan=True)
    if w["frame"] in (0, 3):                                       # global frames: degrees x 1e7
        assert (it.x, it.y) == (round(p[4] * 1e7), round(p[5] * 1e7))
    else:
        assert (it.x, it.y) == (int(p[4]), int(p[5]))
    assert it.z == pytest.approx(p[6], abs=1e-3)


def test_files_read_back_to_the_planned_viewpoints(exported, sortie_plan):
    """Every client's files, read back to ENU, pass through every viewpoint (1 cm) in route order."""
    out, index, scene = exported
    rec = sortie_plan.record
    heights = resolve_heights("takeoff", scene, _takeoff_h(scene, rec), "none.tif")
    want = np.array([rec.viewpoint(i).position for i in rec.route])
    for client in ("qgc-px4", "qgc-ardupilot", "dji", "litchi", "geojson"):
        pts = np.vstack([line for f in _files(index, client) for line in read_polylines(out / f["file"], heights,
                                                                                       scene.origin)])
        d = np.linalg.norm(pts[None, :, :] - want[:, None, :], axis=2)
        hit = d.argmin(axis=1)
        assert d.min(axis=1).max() < 0.01, client
        assert np.all(np.diff(hit) > 0), client


# campus on 2 x 2 of its 60 m cells (14,400 m^2; seed 0 draws houses and towers) instead of its default 3 x 3, for
# about half the planning time; its flat blocks are like town's and school's, its full size is bench_scaling's
SIZES = {"campus": {"area_m2": 14_400.0}}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mini", "zhlp", "town", "school", "campus"])
def test_builtin_scene_exports_clear_the_ground_truth(name, tmp_path):
    """Every export of every built-in scene at its default settings, read back as its client flies
    it (straight lines between waypoints at the exported heights, transits included), keeps 1.5 m
    from the GT."""
    from scenes.build import write_scene
    from scenes.catalog import get_spec
    from sgpg.plan.planner import PlanConfig, plan

    scene_dir = tmp_path / name
    write_scene(get_spec(name, 0, **SIZES.get(name, {})), scene_dir)
    result = plan(scene_dir, PlanConfig())
    scene = SceneRecord.from_folder(scene_dir)
    out = tmp_path / "mission"
    out.mkdir()
    index = export_plan(result.record, scene, result.site, result.config, MissionConfig(), out)
    gt = Raycaster(_load_gt(scene_dir))
    heights = resolve_heights("takeoff", scene, _takeoff_h(scene, result.record), "none.tif")
    for f in index["files"]:
        for line in read_polylines(out / f["file"], heights, scene.origin):
            d, at = polyline_clearance(gt, line)
            assert d >= 1.5, (f["file"], d, at)


def test_geojson_is_valid_rfc7946(exported, sortie_plan):
    import geojson

    out, index, _ = exported
    doc = geojson.loads((out / "mission.geojson").read_text())
    assert doc.is_valid, doc.errors()
    lines = [f for f in doc["features"] if f["geometry"]["type"] == "LineString"]
    assert len(lines) == len(sortie_plan.record.sorties)
    for f in doc["features"]:
        lon, lat, _ = f["geometry"]["coordinates"][0] if f["geometry"]["type"] == "LineString" else f["geometry"]["coordinates"]
        assert -180 <= lon <= 180 and -90 <= lat <= 90
    assert doc["height_reference"].startswith("WGS84 ellipsoid")


def _sized_stop_seconds(record, sortie: int) -> float:
    """The hover time the sortie was sized with (its photo stops, sgpg.route.energy.path_cost)."""
    from sgpg.route.energy import path_cost
    from sgpg.route.flightpath import FlightPath

    f = FlightPath.sorties_of(record)[sortie - 1]
    return path_cost(f.points, f.yaw_deg, f.pitch_deg, f.photo, sortie_plan_uav()).hover_s


def _model_turns(headings, pitches) -> float:
    """Turn-then-tilt seconds of a file's stops in order, the first from a half turn and a level gimbal."""
    from sgpg.route.stops import FIRST_TURN_DEG, angle_diff_deg

    u = sortie_plan_uav()
    dy = [FIRST_TURN_DEG] + [float(angle_diff_deg(a, b)) for a, b in zip(headings[1:], headings[:-1])]
    dp = [pitches[0]] + list(np.diff(pitches))
    return float(np.sum(np.abs(dy)) / u.yaw_rate_dps + np.sum(np.abs(dp)) / u.gimbal_rate_dps)


def test_every_file_waits_as_its_sortie_was_sized(sortie_plan, mini_scene, tmp_path):
    """One stop model: the waits each client's file commands (plus the turns it commands, at the sized rates)
    add up to the stop time the sortie's energy was sized with."""
    out = tmp_path
    index = export_plan(sortie_plan.record, SceneRecord.from_folder(mini_scene), sortie_plan.site, sortie_plan.config,
                        MissionConfig(), out)
    whole = [f for f in index["files"] if f.get("parts") == 1]
    assert {f["client"].split("-")[0] for f in whole} >= {"qgc", "dji", "litchi"}
    for f in whole:
        sized = _sized_stop_seconds(sortie_plan.record, f["sortie"])
        if f["client"] == "qgc-ardupilot":          # the delays carry the whole stop
            items = json.loads((out / f["file"]).read_text())["mission"]["items"]
            written = sum(it["params"][0] for it in items if it["command"] == 93)
        elif f["client"].startswith("dji"):
            with zipfile.ZipFile(out / f["file"]) as z:
                doc = etree.fromstring(z.read("wpmz/waylines.wpml"))
            p = {k: [float(e.text) for e in doc.iter(f"{{{NS['wpml']}}}{k}")]
                 for k in ("aircraftHeading", "gimbalPitchRotateAngle", "hoverTime")}
            written = sum(p["hoverTime"]) + _model_turns(p["aircraftHeading"], p["gimbalPitchRotateAngle"])
        elif f["client"] == "litchi":
            with open(out / f["file"]) as fh:
                acts = [(int(r[f"actiontype{k}"]), float(r[f"actionparam{k}"])) for r in csv.DictReader(fh)
                        for k in range(1, 16)]
            written = (sum(v for a, v in acts if a == 0) / 1000
                       + _model_turns([v for a, v in acts if a == 4], [v for a, v in acts if a == 5]))
        else:
            continue
        assert written == pytest.approx(sized, abs=0.01 * (1 + f["photos"])), f["file"]


def test_ardupilot_holds_its_heading_along_legs(exported):
    from sgpg.mission.returns import read_params

    out, index, _ = exported
    for f in _files(index, "qgc-ardupilot"):
        assert read_params((out / f["params"]).read_text())["WP_YAW_BEHAVIOR"] == 0
