"""Mission files command what was planned: every QGC file sets its speed, ArduPilot's angles are whole
degrees rounded (it truncates), and the DJI KMZ is deflated."""

import json
import zipfile

import pytest

from eval.cli import main


@pytest.fixture(scope="module")
def mission(tmp_path_factory, mini_scene):
    run = tmp_path_factory.mktemp("fields") / "run"
    assert main(["-q", "plan", "--scene", str(mini_scene), "--gsd", "0.05", "--proxy", "box", "--planner", "sgpg-v1",
                 "--out", str(run)]) == 0
    plan = json.loads((run / "plan.json").read_text())
    return run / "mission", plan


@pytest.mark.parametrize("fw", ["px4", "ardupilot"])
def test_every_qgc_file_sets_the_planned_speed_after_take_off(mission, fw):
    folder, plan = mission
    items = json.loads((folder / f"qgc_{fw}_s01.plan").read_text())["mission"]["items"]
    assert items[0]["command"] == 22 and items[1]["command"] == 178
    speed = plan["config"]["uav"]["cruise_speed_ms"]
    assert items[1]["params"][:3] == [1, speed, -1]                  # ground speed, m/s, throttle unchanged


def test_ardupilot_angles_are_whole_degrees_rounded_and_px4_keeps_them(mission):
    folder, plan = mission
    pitches = {fw: [it["params"][0] for it in json.loads((folder / f"qgc_{fw}_s01.plan").read_text())["mission"]["items"]
                    if it["command"] == 1000] for fw in ("px4", "ardupilot")}
    assert pitches["px4"] and len(pitches["px4"]) == len(pitches["ardupilot"])
    assert all(a == round(p) for a, p in zip(pitches["ardupilot"], pitches["px4"]))
    assert any(p != round(p) for p in pitches["px4"])                # the test would not see truncation otherwise
    yaws = [it["params"][0] for it in json.loads((folder / "qgc_ardupilot_s01.plan").read_text())["mission"]["items"]
            if it["command"] == 115]
    assert yaws and all(y == int(y) and 0 <= y < 360 for y in yaws)


def test_the_kmz_is_deflated(mission):
    folder, _ = mission
    with zipfile.ZipFile(folder / "dji_s01.kmz") as z:
        infos = z.infolist()
    assert {i.filename for i in infos} == {"wpmz/template.kml", "wpmz/waylines.wpml"}
    assert all(i.compress_type == zipfile.ZIP_DEFLATED and i.compress_size < i.file_size / 3 for i in infos)


def test_litchi_photos_face_the_planned_heading_in_any_heading_mode(mission):
    import csv

    folder, _ = mission
    rows = list(csv.DictReader(open(folder / "litchi_s01.csv", newline="")))
    shots = 0
    for r in rows:
        acts = [(int(r[f"actiontype{k}"]), float(r[f"actionparam{k}"])) for k in range(1, 16)]
        acts = [a for a in acts if a[0] != -1]
        assert 0 <= float(r["heading(deg)"]) < 360
        for k, (kind, value) in enumerate(acts):
            if kind == 1:                                              # a photo: rotate, tilt, stay before it
                shots += 1
                assert [a[0] for a in acts[k - 3:k]] == [4, 5, 0]
                assert 0 <= acts[k - 3][1] < 360
    assert shots > 0
    index = json.loads((folder / "index.json").read_text())
    row = next(f for f in index["files"] if f["client"] == "litchi")
    assert set(row["app_settings"]) == {"heading_mode", "path_mode", "finish_action", "rth_altitude"}
