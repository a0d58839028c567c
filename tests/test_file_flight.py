"""Flying the written files (sgpg fly --mission): each client's file read back as its client commands it, flown
under physics, photos where the plan says, the battery above its reserve; bad files refused in one line."""

from __future__ import annotations

import json
import shutil

import pytest

from sgpg.contract.records import SceneRecord
from sgpg.errors import InputError
from sgpg.mission import export_plan, takeoff_height
from sgpg.mission.commands import read_mission
from sgpg.mission.config import MissionConfig
from sgpg.mission.heights import resolve_heights
from sgpg.route.sorties import BatteryConfig
from sim.config import FlightConfig
from sim.file_flight import fly_file, match_photos


@pytest.fixture(scope="module")
def files60(mini_scene, tmp_path_factory):
    """mini at 3 cm on a 60 Wh battery (several sorties), every client's files."""
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig
    from sgpg.route.solver import RouteConfig

    res = plan(mini_scene, PlanConfig(GeometryConfig(0.03), route=RouteConfig(iterations=10),
                                      battery=BatteryConfig(capacity_wh=60.0)))
    out = tmp_path_factory.mktemp("files60")
    scene = SceneRecord.from_folder(mini_scene)
    index = export_plan(res.record, scene, res.site, res.config, MissionConfig(), out)
    heights = resolve_heights("takeoff", scene, takeoff_height(res.record, scene), "none.tif")
    return res.record, scene, heights, out, {r["file"]: r for r in index["files"]}


def _read(files60, name):
    record, scene, heights, out, _ = files60
    return read_mission(out / name, heights, scene.origin, 5.0)


def test_every_file_reads_back_as_its_client_commands_it(files60):
    record, _, _, out, rows = files60
    for name, row in rows.items():
        if name.endswith(".geojson"):
            continue
        m = _read(files60, name)
        assert m.photos == row["photos"], name
        assert m.steps[0].kind in ("goto", "speed") and m.steps[-1].kind == "land"
        targets = match_photos(m, record)
        assert len(targets) == m.photos
        if m.client == "qgc-ardupilot":          # the turn and the gimbal run during the wait before the shutter
            waits = [s for s in m.steps if s.kind == "wait" and s.during]
            assert len(waits) == m.photos and all([d.kind for d in w.during] == ["yaw", "gimbal"] for w in waits)
            assert not any(s.face_leg for s in m.steps if s.kind == "goto")     # WP_YAW_BEHAVIOR 0 from .params


def test_ardupilot_without_its_params_faces_along_the_legs(files60, tmp_path):
    _, _, _, out, rows = files60
    name = next(n for n in rows if n.startswith("qgc_ardupilot"))
    shutil.copy(out / name, tmp_path / name)                  # the .plan alone: ArduPilot's default yaw behaviour
    record, scene, heights, _, _ = files60
    m = read_mission(tmp_path / name, heights, scene.origin, 5.0)
    assert any(s.face_leg for s in m.steps if s.kind == "goto")


def test_bad_files_are_refused_in_one_line(files60, tmp_path):
    record, scene, heights, out, rows = files60
    name = next(n for n in rows if n.startswith("qgc_px4"))
    broken = tmp_path / name
    broken.write_text((out / name).read_text()[:500])
    with pytest.raises(InputError, match="cannot be read"):
        read_mission(broken, heights, scene.origin, 5.0)
    with pytest.raises(InputError, match="not a mission file"):
        read_mission(out / "index.json", heights, scene.origin, 5.0)
    with pytest.raises(InputError, match="does not exist"):
        read_mission(tmp_path / "none.plan", heights, scene.origin, 5.0)
    # a file of another plan: its photos are not this plan's viewpoints
    doc = json.loads((out / name).read_text())
    for it in doc["mission"]["items"]:
        if it["command"] == 16:
            it["params"][4] += 0.0003                          # about 33 m north
    moved = tmp_path / "moved.plan"
    moved.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="not a mission of this plan"):
        match_photos(read_mission(moved, heights, scene.origin, 5.0), record)


@pytest.mark.slow
@pytest.mark.parametrize("prefix", ["qgc_px4", "qgc_ardupilot", "dji", "litchi"])
def test_each_client_file_flies_its_sortie_safely(files60, mini_scene, tmp_path, prefix):
    """The first sortie's file of each client, flown in wind as the client would: every photo taken at its
    viewpoint, the energy within the sortie's sizing, the battery above its reserve."""
    record, _, _, out, rows = files60
    name = sorted(n for n in rows if n.startswith(prefix) and rows[n].get("parts") == 1)[0]
    s = fly_file(_read(files60, name), record, mini_scene, tmp_path, FlightConfig(poses_only=True, seed=1), rows[name])
    assert s["status"] == "ok" and s["photos"] == s["photos_in_file"] > 0
    assert s["energy_ratio_to_sized"] <= 1.0 and s["above_reserve"]
    e = s["errors"]
    assert e["position_m"]["max"] < 0.6                        # the camera's lever arm, plus a Litchi/DJI merge
    assert e["yaw_deg"]["max"] < (0.6 if prefix == "qgc_ardupilot" else 0.3)     # ArduPilot keeps whole degrees
    assert e["pitch_deg"]["max"] < (0.6 if prefix == "qgc_ardupilot" else 0.3)
    assert s["gimbal_commands_skipped"] == 0
    assert json.loads((tmp_path / "summary.json").read_text())["file"] == name


@pytest.mark.slow
def test_an_ardupilot_wait_shorter_than_its_turn_skips_the_gimbal(files60, mini_scene, tmp_path):
    """ArduPilot runs CONDITION_YAW and then the gimbal command during the next NAV_DELAY: a delay that ends
    before the turn leaves the gimbal where it was (what the stop model's ordering prevents)."""
    from dataclasses import replace

    record, _, _, _, rows = files60
    m = _read(files60, next(n for n in rows if n.startswith("qgc_ardupilot")))
    first = next(i for i, s in enumerate(m.steps) if s.kind == "wait" and s.during)
    yaw, gimbal = m.steps[first].during
    steps = list(m.steps)
    steps[first] = replace(steps[first], value=0.2, during=(replace(yaw, value=yaw.value + 90.0, rate=10.0), gimbal))
    cut = next(i for i in range(first + 1, len(steps)) if steps[i].kind == "photo") + 1
    short = replace(m, steps=tuple(steps[:cut]) + (steps[-1],))
    s = fly_file(short, record, mini_scene, tmp_path, FlightConfig(poses_only=True, clean=True))
    assert s["gimbal_commands_skipped"] == 1 and s["photos"] == 1
    cap = json.loads((tmp_path / "captures.json").read_text())[0]
    assert abs(cap["pitch_deg"] - cap["pitch_commanded_deg"]) > 5.0        # the gimbal never moved (level)
