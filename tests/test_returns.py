"""Return to launch: the altitude each file sets clears the straight way home from every point of its flight,
is written where each client takes it, and `sgpg check` finds a file that would not."""

import json
import zipfile

import numpy as np
import pytest
import trimesh

from eval.cli import main
from sgpg.errors import PlanningError
from sgpg.mission.returns import for_client, params_text, read_params, return_altitude, return_clearance
from sgpg.site.build import build_site
from sgpg.site.sdsm import SDSMConfig


@pytest.fixture(scope="module")
def tower_site():
    """Flat ground and one 30 m tower (10 x 10 m) at x = 50 m, between home (x = 0) and the far side."""
    ground = trimesh.creation.box((200, 60, 0.2))
    ground.apply_translation((50, 0, -0.1))
    tower = trimesh.creation.box((10, 10, 30))
    tower.apply_translation((50, 0, 15))
    return build_site(trimesh.util.concatenate([ground, tower]), SDSMConfig(), 0.0)


def test_the_way_home_past_a_tower_climbs_above_it_and_a_near_flight_does_not(tower_site):
    home = np.array([0.0, 0.0, 3.0])
    beyond = np.array([[0, 0, 3.0], [0, 20, 12.0], [90, 20, 12.0], [90, -20, 12.0], [0, -20, 12.0], [0, 0, 3.0]])  # around it
    near = np.array([[0, 0, 3.0], [20, -20, 8.0], [20, 20, 8.0], [0, 0, 3.0]])          # nothing under it
    high = return_altitude(beyond, home, tower_site.sdsm, 0.0)
    low = return_altitude(near, home, tower_site.sdsm, 0.0)
    assert 30 + 2 + 1 <= high <= 30 + 2 + 1 + 1 and low <= 4
    d, _ = return_clearance(beyond, home, high, tower_site.raycaster)
    assert d >= 2.0 - 1e-6                                    # the margin kept on the way home from every point
    d_default, where = return_clearance(beyond, home, 15.0, tower_site.raycaster)    # ArduPilot's default 15 m
    assert d_default < 0.5 and 45 <= where[0] <= 55


def test_client_limits_and_parameter_files():
    assert for_client(13.0, "dji", "f") == 20.0 and for_client(13.0, "px4", "f") == 13.0
    with pytest.raises(PlanningError, match="above the 150 m px4 takes"):
        for_client(160.0, "px4", "qgc_px4_s01.plan")
    px4, ardu = read_params(params_text("px4", 34.0, "x")), read_params(params_text("ardupilot", 34.0, "x"))
    assert px4 == {"RTL_RETURN_ALT": 34.0, "RTL_TYPE": 0, "NAV_DLL_ACT": 2, "NAV_RCL_ACT": 2}
    assert ardu == {"RTL_ALT": 3400, "RTL_CONE_SLOPE": 0.0, "FS_GCS_ENABLE": 1, "FS_THR_ENABLE": 1, "WP_YAW_BEHAVIOR": 0}
    assert read_params(params_text("px4", 34.0, "x", 30.0))["MPC_YAWRAUTO_MAX"] == 30.0    # the sized yaw rate
    text = params_text("px4", 34.0, "x")
    assert text.splitlines()[3] == "# Vehicle-Id Component-Id Name Value Type"
    assert "1\t1\tRTL_RETURN_ALT\t34.000000\t9" in text.splitlines()


def test_every_file_sets_its_return_and_check_finds_one_that_does_not(tmp_path, mini_scene, capsys):
    run = tmp_path / "run"
    assert main(["-q", "plan", "--scene", str(mini_scene), "--gsd", "0.05", "--proxy", "box", "--planner", "sgpg-v1",
                 "--out", str(run)]) == 0
    out = capsys.readouterr().out
    assert "sortie 1: return altitude above take-off PX4" in out
    index = json.loads((run / "mission" / "index.json").read_text())
    files = {f["file"]: f for f in index["files"]}
    for name in ("qgc_px4_s01.plan", "qgc_ardupilot_s01.plan"):
        params = read_params((run / "mission" / files[name]["params"]).read_text())
        alt = params.get("RTL_RETURN_ALT") or params["RTL_ALT"] / 100
        assert alt == files[name]["return_altitude_m"] and files[name]["min_return_clearance_to_proxy_m"] >= 2.0 - 0.05
    with zipfile.ZipFile(run / "mission" / "dji_s01.kmz") as z:
        wpml = z.read("wpmz/waylines.wpml").decode()
    assert f"<wpml:globalRTHHeight>{files['dji_s01.kmz']['return_altitude_m']:.1f}</wpml:globalRTHHeight>" in wpml
    assert main(["-q", "check", "--run", str(run)]) == 0
    capsys.readouterr()
    p = run / "mission" / files["qgc_px4_s01.plan"]["params"]
    p.write_text(p.read_text().replace(f"RTL_RETURN_ALT\t{files['qgc_px4_s01.plan']['return_altitude_m']:.6f}",
                                       "RTL_RETURN_ALT\t2.000000").replace("NAV_DLL_ACT\t2", "NAV_DLL_ACT\t0"))
    assert main(["-q", "check", "--run", str(run)]) == 1
    text = capsys.readouterr().out
    line = next(l for l in text.splitlines() if "qgc_px4_s01.plan: return at" in l)
    assert "return at 2 m" in line and "the way home passes" in line and "lost link does not return: NAV_DLL_ACT" in line


def test_the_take_off_height_is_the_ground_under_the_hover_point():
    """A take-off point on a 3 m terrace: heights above take-off start on the terrace, not at the scene's ground."""
    import trimesh
    from shapely.geometry import box as sbox

    from scenes import geometry as geo
    from sgpg.geometry.raycast import Raycaster
    from sgpg.mission import takeoff_ground_z

    mesh = trimesh.util.concatenate([geo.cap(sbox(-50, -50, 50, 50).difference(sbox(0, 0, 20, 20)), 0.0),
                                     geo.prism(sbox(0, 0, 20, 20), 0.0, 3.0, bottom=False)])

    class Plan:
        home = [10.0, 10.0, 6.0]

    class Scene:
        ground_z = 0.0

    assert takeoff_ground_z(Plan(), Scene(), Raycaster(mesh)) == pytest.approx(3.0)
    assert takeoff_ground_z(Plan(), Scene()) == 0.0                          # without the proxy: the scene's ground
