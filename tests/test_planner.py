import json
from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import box as sbox

from scenes import geometry as geo
from sgpg.contract.files import dumps
from sgpg.errors import InputError, PlanningError
from sgpg.mission.geodesy import enu_to_geodetic, geodetic_to_enu
from sgpg.plan.planner import PlanConfig, plan
from sgpg.primitives.candidates import GeometryConfig
from sgpg.route.solver import RouteConfig

CONTRACT_VIEW_KEYS = {"id", "position", "yaw_deg", "pitch_deg", "target", "normal", "primitive"}
# planning_time_s, a wall-clock time, is in planning/timings.json so that plan.json is deterministic
CONTRACT_METRICS = {"n_viewpoints", "path_length_m", "flight_time_s", "energy_j", "reconstructable_fraction"}


def test_plan_contract(mini_plan):
    result, _ = mini_plan
    p = json.loads(dumps(result.plan))
    for key in ("scene", "proxy", "planner", "camera", "gsd_m", "overlap", "viewpoints", "route", "legs", "metrics"):
        assert key in p
    assert set(p["camera"]) >= {"width", "height", "fx", "fy", "cx", "cy"}
    assert set(p["overlap"]) == {"forward", "side"}
    assert all(CONTRACT_VIEW_KEYS <= set(v) for v in p["viewpoints"])
    assert {v["primitive"] for v in p["viewpoints"]} <= {"polygon", "line", "point"}
    assert CONTRACT_METRICS <= set(p["metrics"])
    assert sorted(p["route"]) == list(range(len(p["viewpoints"])))
    assert len(p["legs"]) == len(p["route"]) + 1
    assert p["metrics"]["n_viewpoints"] == len(p["viewpoints"])
    assert p["metrics"]["reconstructable_fraction"] >= 0.95


def test_plan_is_safe(mini_plan):
    result, _ = mini_plan
    sdsm = result.geometry.sdsm
    vp = result.viewpoints
    assert not sdsm.inside(vp.position).any()
    assert result.geometry.raycaster.segments_clear(vp.target + vp.normal * 1e-3, vp.position, skip_start=0.05).all()
    nodes = np.vstack([result.home, vp.position])
    order = result.route.order + [0]
    for k, (a, b) in enumerate(zip(order, order[1:])):
        pts = np.vstack([nodes[a], result.route.legs[k], nodes[b]])
        assert sdsm.segments_clear(pts[:-1], pts[1:]).all()
    # heading and pitch point at the target, gimbal within range
    d = vp.directions
    to_target = (vp.target - vp.position) / np.linalg.norm(vp.target - vp.position, axis=1, keepdims=True)
    np.testing.assert_allclose(d, to_target, atol=1e-6)
    assert (np.degrees(vp.pitch) >= -90 - 1e-9).all() and (np.degrees(vp.pitch) <= 30 + 1e-9).all()


def test_submodular_log(mini_plan):
    result, _ = mini_plan
    s = result.plan["diagnostics"]["submodular"]
    eh = np.array(s["eh"])
    assert len(eh) == s["selected"] >= 1
    assert (np.diff(eh) <= 1e-6).all()          # expected gain of the chosen view never rises
    assert s["stop_reason"]
    assert len(s["delta_h"]) == len(eh) and (np.array(s["delta_h"]) >= 0).all()
    shares = np.array(s["recon_share"])
    assert (np.diff(shares) >= -1e-12).all()


def test_plan_is_deterministic(mini_scene, mini_plan):
    result, cfg = mini_plan
    again = plan(mini_scene, cfg)
    assert dumps(again.plan) == dumps(result.plan)


@pytest.mark.parametrize("kind", ["oblique", "nadir"])
def test_baselines_make_plans(mini_scene, kind):
    cfg = PlanConfig(GeometryConfig(0.03), planner=kind, proxy="box",
                     route=RouteConfig(iterations=5))
    r = plan(mini_scene, cfg)
    vp = r.viewpoints
    assert len(vp) > 0 and not r.site.sdsm.inside(vp.position).any() and r.geometry is None
    pitches = np.round(np.degrees(vp.pitch))
    if kind == "nadir":
        assert set(pitches) == {-90}
    else:
        assert set(pitches) == {-90, -45}
        assert abs((pitches == -45).sum() - 4 * (pitches == -90).sum()) <= 4 * 4
    z = vp.position[:, 2]
    assert np.ptp(z) < 1e-9                       # one fixed altitude
    assert {v["primitive"] for v in r.plan["viewpoints"]} == {"grid"}


def test_the_oblique_grid_covers_the_site_as_a_survey(mini_scene):
    """Each oblique direction is the nadir grid moved back along its look by altitude x tan 45 deg: its
    images' axes meet the ground at the nadir stations (inside the site + half a footprint), so the
    north-looking views are flown south of the area, and the nadir images are the nadir planner's."""
    cfg = PlanConfig(GeometryConfig(0.03), planner="oblique", proxy="box", route=RouteConfig(iterations=5))
    vp = plan(mini_scene, cfg).viewpoints
    nadir = plan(mini_scene, replace(cfg, planner="nadir")).viewpoints
    key = lambda p: sorted(tuple(np.round(x, 6)) for x in p)
    down = np.isclose(vp.pitch, -np.pi / 2)
    assert key(vp.position[down]) == key(nadir.position)
    ground = float(json.loads((mini_scene / "scene.json").read_text())["ground_z"])
    alt = float(nadir.position[0, 2] - ground)
    for yaw_deg in (0, 90, 180, -90):
        mine = ~down & np.isclose(np.degrees(vp.yaw), yaw_deg)
        look = np.c_[np.sin(vp.yaw[mine]), np.cos(vp.yaw[mine]), np.zeros(mine.sum())]
        assert key(vp.position[mine] + alt * look) == key(nadir.position)
    south = vp.position[~down & np.isclose(vp.yaw, 0.0), 1].min()
    assert south == pytest.approx(nadir.position[:, 1].min() - alt)


def test_sgpg_v1_is_polygon_and_line_views_only(mini_scene, mini_plan):
    """The overlap study's planner (paper Table 2): the V1 views, no submodular or extra line views,
    and fewer views at a lower overlap."""
    full, cfg = mini_plan
    v1 = plan(mini_scene, replace(cfg, planner="sgpg-v1"))
    kinds = {v["primitive"].split(":")[0] for v in v1.plan["viewpoints"]}
    assert "point" not in kinds and len(v1.viewpoints) < len(full.viewpoints)
    assert "submodular" not in v1.plan["diagnostics"]
    low = plan(mini_scene, replace(cfg, planner="sgpg-v1", geometry=replace(cfg.geometry, forward=0.3, side=0.3)))
    assert len(low.viewpoints) < len(v1.viewpoints)
    assert low.metrics["reconstructable_fraction"] <= v1.metrics["reconstructable_fraction"]


def test_nothing_placeable_is_one_clear_error(tmp_path):
    ceiling = geo.cap(sbox(-10, -10, 10, 10), 3.0, up=False)   # only a downward face, 3 m up
    import json as _json

    scene = tmp_path / "scene"
    scene.mkdir()
    ceiling.export(scene / "proxy_inter.obj")
    (scene / "scene.json").write_text(_json.dumps({"ground_z": 0.0, "origin": {"lat_deg": 0, "lon_deg": 0, "h_m": 0},
                                                    "proxies": {"inter": {"mesh": "proxy_inter.obj"}}}))
    with pytest.raises(PlanningError, match="no viewpoint could be placed"):
        plan(scene, PlanConfig(GeometryConfig(0.03)))


def test_bad_plan_inputs(mini_scene):
    with pytest.raises(InputError, match="GSD"):
        plan(mini_scene, PlanConfig(GeometryConfig(-0.01)))
    with pytest.raises(InputError, match="overlap"):
        plan(mini_scene, PlanConfig(GeometryConfig(0.02, forward=1.2)))
    with pytest.raises(InputError, match="unknown camera preset"):
        plan(mini_scene, PlanConfig(GeometryConfig(0.02), camera="hasselblad"))
    with pytest.raises(InputError, match="unknown planner"):
        PlanConfig(GeometryConfig(0.02), planner="magic")


def test_geodesy_roundtrip():
    origin = (47.3769, 8.5417, 410.0)
    enu = np.array([[0, 0, 0], [100.0, -50.0, 30.0], [-2000.0, 1500.0, 120.0]])
    llh = enu_to_geodetic(enu, origin)
    np.testing.assert_allclose(llh[0], origin, atol=1e-9)
    np.testing.assert_allclose(geodetic_to_enu(llh, origin), enu, atol=1e-6)
    # 100 m east at 47.38 N is 100 / (111320 cos(lat)) degrees of longitude
    assert llh[1, 1] - origin[1] == pytest.approx(100 / (111320 * np.cos(np.radians(origin[0]))), rel=3e-3)


def test_plan_command_writes_run_folder(mini_scene, tmp_path, capsys):
    from eval.cli import main

    run = tmp_path / "run"
    args = ["-q", "plan", "--scene", str(mini_scene), "--gsd", "0.04", "--proxy", "box", "--out", str(run),
            "--set", "plan.planner.route.iterations=3"]
    assert main(args) == 0
    assert (run / "plan.json").is_file() and (run / "plan.png").is_file()
    assert (run / "scene").is_symlink() and (run / "scene" / "scene.json").is_file()          # linked scene
    assert {"qgc_px4_s01.plan", "qgc_ardupilot_s01.plan", "dji_s01.kmz", "litchi_s01.csv", "mission.geojson",
            "index.json"} <= {p.name for p in (run / "mission").iterdir()}
    assert {p.name for p in (run / "planning").iterdir()} == {"geometry.npz", "flight_polyline.npz", "timings.json"}
    capsys.readouterr()
    assert main(args) == 0 and "up to date" in capsys.readouterr().out       # same settings: nothing to do
    assert main(args[:-2] + ["--set", "plan.planner.route.iterations=4"]) == 2    # other settings: protected
    assert "--overwrite" in capsys.readouterr().err


def test_ablation_removes_a_seeded_share_of_views(mini_plan, mini_scene):
    from dataclasses import replace as dc_replace

    from sgpg.plan.planner import ablate

    result, cfg = mini_plan
    vp = result.viewpoints
    diag: dict = {}
    a = ablate(vp, dc_replace(cfg, ablate_views=0.25, ablate_seed=1), diag)
    b = ablate(vp, dc_replace(cfg, ablate_views=0.25, ablate_seed=1), {})
    c = ablate(vp, dc_replace(cfg, ablate_views=0.25, ablate_seed=2), {})
    assert len(a) == len(vp) - round(0.25 * len(vp)) and diag["ablation"]["removed"] == len(vp) - len(a)
    assert np.array_equal(a.position, b.position) and not np.array_equal(a.position, c.position)
    assert ablate(vp, cfg, {}) is vp
    with pytest.raises(InputError, match="ablate"):
        dc_replace(cfg, ablate_views=1.0)
    full = plan(mini_scene, dc_replace(cfg, ablate_views=0.5, ablate_seed=3))
    assert full.record.diagnostics["ablation"]["removed"] == round(0.5 * full.record.diagnostics["ablation"]["views_before"])
    assert full.metrics["n_viewpoints"] == full.record.diagnostics["ablation"]["views_before"] - \
        full.record.diagnostics["ablation"]["removed"]
