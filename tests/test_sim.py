import json
import os

import numpy as np
import pytest

from sgpg.contract.records import PlanRecord
from sgpg.errors import InputError
from sgpg.geometry.camera import get_camera
from sgpg.geometry.orientation import cam_from_world
from sim.config import FlightConfig
from sim.control import Controller
from sim.flight import fly
from sim.params import VehicleParams
from sim.vehicle import Vehicle
from sim.world import World

CLEAN = FlightConfig(clean=True)


def _hold(world, vehicle, ctrl, ref, seconds, wind=np.zeros(3), step_at=None, step_ref=None):
    dt = world.timestep
    log = []
    for k in range(int(seconds / dt)):
        if step_at is not None and k * dt >= step_at:
            ref = step_ref
        st = vehicle.state()
        T, tau = ctrl(*st, ref, np.zeros(3), np.zeros(3), 0.0, dt)
        vehicle.apply(vehicle.rotor_speeds_for(T, tau), wind, dt, st)
        world.step()
        log.append(st[0])
    return np.arange(len(log)) * dt, np.array(log)


@pytest.fixture()
def physics(mini_scene):
    world = World(mini_scene, egl=False)
    v = Vehicle(world, VehicleParams(), np.array([12.0, -12.0, 15.0]))
    inertia = np.array(world.p.getDynamicsInfo(v.body, -1, physicsClientId=world.cid)[2])
    yield world, v, Controller(v.mass, inertia)
    world.close()


@pytest.mark.slow
@pytest.mark.parametrize("wind", [(0.0, 0.0, 0.0), (3.0, -2.0, 0.0)])
def test_hover_holds_position(physics, wind):
    world, v, ctrl = physics
    ref = np.array([12.0, -12.0, 15.0])
    t, pos = _hold(world, v, ctrl, ref, 25.0, wind=np.array(wind))
    settled = pos[t > 15.0]
    assert np.linalg.norm(settled - ref, axis=1).max() < 0.05


@pytest.mark.slow
def test_step_settles_without_overshoot(physics):
    world, v, ctrl = physics
    a, b = np.array([12.0, -12.0, 15.0]), np.array([2.0, -12.0, 15.0])
    t, pos = _hold(world, v, ctrl, a, 30.0, step_at=5.0, step_ref=b)
    x = pos[t > 5.0, 0]
    overshoot = (b[0] - x.min()) / 10.0
    assert overshoot < 0.10
    assert np.linalg.norm(pos[-1] - b) < 0.05


@pytest.mark.slow
def test_hover_energy_matches_momentum_theory(mini_scene):
    world = World(mini_scene, egl=False)
    try:
        par = VehicleParams()
        v = Vehicle(world, par, np.array([12.0, -12.0, 15.0]))
        ctrl = Controller(v.mass, np.array(world.p.getDynamicsInfo(v.body, -1, physicsClientId=world.cid)[2]))
        _hold(world, v, ctrl, np.array([12.0, -12.0, 15.0]), 5.0)      # settle first
        energy, dt = 0.0, world.timestep
        for _ in range(int(60.0 / dt)):
            st = v.state()
            T, tau = ctrl(*st, np.array([12.0, -12.0, 15.0]), np.zeros(3), np.zeros(3), 0.0, dt)
            thrusts = v.apply(v.rotor_speeds_for(T, tau), np.zeros(3), dt, st)
            world.step()
            energy += par.electrical_power(thrusts) * dt
        # momentum theory: P = (W/4)^1.5 * 4 / sqrt(2 rho A) / FM + avionics
        W = par.weight_n
        expected = 60.0 * (4 * (W / 4) ** 1.5 / np.sqrt(2 * par.air_density * par.disc_area_m2) / par.figure_of_merit
                           + par.avionics_w)
        assert energy == pytest.approx(expected, rel=0.05)
    finally:
        world.close()


@pytest.mark.slow
def test_camera_projects_markers_within_one_pixel(mini_scene):
    from sim.camera import render

    world = World(mini_scene)
    try:
        p = world.p
        cam = get_camera("p4rtk_sim")
        C = np.array([14.0, -16.0, 12.0])
        yaw, pitch = np.radians(30.0), np.radians(-40.0)
        cfw = cam_from_world(C, yaw, pitch)
        # markers in front of the camera at different image positions
        pix = [(512, 384), (150, 120), (900, 650), (800, 150), (200, 600)]
        R, t = cfw[:, :3], cfw[:, 3]
        markers = []
        for u, vv in pix:
            ray = np.linalg.inv(cam.K) @ [u, vv, 1.0]
            X = R.T @ (ray * 8.0 - t)          # 8 m in front along that pixel's ray
            vis = p.createVisualShape(p.GEOM_SPHERE, radius=0.06, rgbaColor=[1, 0, 0, 1], physicsClientId=world.cid)
            markers.append((p.createMultiBody(0, -1, vis, basePosition=X.tolist(), physicsClientId=world.cid), X))
        rgb = render(world, cam, cfw)
        for body, X in markers:
            for other, _ in markers:
                p.changeVisualShape(other, -1, rgbaColor=[1, 0, 0, 1 if other == body else 0], physicsClientId=world.cid)
            img = render(world, cam, cfw).astype(int)
            red = (img[:, :, 0] > 120) & (img[:, :, 1] < 40) & (img[:, :, 2] < 40)
            assert red.sum() > 20
            vs, us = np.nonzero(red)
            measured = np.array([us.mean() + 0.5, vs.mean() + 0.5])     # pixel centres at +0.5
            xc = R @ X + t
            expected = (cam.K @ xc)[:2] / xc[2]
            assert np.linalg.norm(measured - expected) < 1.0
        assert rgb.shape == (cam.height, cam.width, 3)
    finally:
        world.close()


def _hand_plan(run, scene, viewpoints, home, legs=None):
    run.mkdir(parents=True, exist_ok=True)
    if not (run / "scene").exists():
        os.symlink(scene, run / "scene")
    cam = get_camera("p4rtk_sim")
    plan = {"scene": "scene", "proxy": "inter", "planner": "sgpg", "overlap": {"forward": 0.53, "side": 0.53},
            "camera": cam.to_dict(), "home": home, "gsd_m": 0.02,
            "viewpoints": [{"id": i, "position": p, "yaw_deg": y, "pitch_deg": pt, "target": p, "normal": [0, 0, 1],
                            "primitive": "polygon"} for i, (p, y, pt) in enumerate(viewpoints)],
            "route": list(range(len(viewpoints))), "legs": legs or [[] for _ in range(len(viewpoints) + 1)],
            "metrics": {"flight_time_s": 60.0, "energy_j": 30000.0}}
    (run / "plan.json").write_text(json.dumps(plan))


def _fly(run, cfg):
    return fly(PlanRecord.from_json(run / "plan.json"), run / "scene", run / "flight", cfg)


@pytest.mark.slow
def test_pose_at_shutter_within_settle_thresholds(mini_scene, tmp_path):
    run = tmp_path / "run"
    vps = [([10.0, -14.0, 14.0], 45.0, -90.0), ([14.0, 10.0, 12.0], -120.0, -30.0), ([-15.0, -14.0, 10.0], 170.0, 0.0)]
    _hand_plan(run, mini_scene, vps, [16.0, -16.0, 4.0])
    s = _fly(run, FlightConfig())                             # default realism: wind and gusts on
    assert s.status == "ok" and s.captures == 3 and s.not_settled == 0
    caps = json.loads((run / "flight" / "captures.json").read_text())
    cfg = FlightConfig()
    for c, (p, y, pt) in zip(caps, vps):
        assert np.linalg.norm(np.array(c["position_actual"]) - p) < cfg.settle_pos_m + 0.02
        assert abs((c["yaw_deg"] - y + 180) % 360 - 180) < cfg.settle_yaw_deg + 0.2
        assert abs(c["pitch_deg"] - pt) < cfg.settle_gimbal_deg + 0.2
        assert abs(c["roll_deg"]) < 0.5
        assert (run / "flight" / c["image"]).is_file()
        R = np.array(c["cam_from_world"])[:, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=3e-6)    # captures.json keeps six decimals: 2 x 3 x 5e-7
        # reported positions carry RTK noise; actual ones do not
        assert np.linalg.norm(np.array(c["position_reported"]) - c["position_actual"]) < 0.2
    assert s.energy_ratio_sim_to_plan is not None and s.energy_ratio_sim_to_plan > 0   # reported, not asserted equal
    tel = (run / "flight" / "telemetry.csv").read_text().splitlines()
    assert tel[0].startswith("t_s,x,y,z") and len(tel) > 100


@pytest.mark.slow
def test_route_through_a_building_crashes(mini_scene, tmp_path):
    run = tmp_path / "run"
    # the block building spans x -11..1, y -1..8, 8 m high: fly from its east side straight through it
    vps = [([6.0, 3.5, 4.0], -90.0, 0.0), ([-16.0, 3.5, 4.0], -90.0, 0.0)]
    _hand_plan(run, mini_scene, vps, [6.0, -2.0, 4.0])
    s = _fly(run, CLEAN)
    assert s.status == "crashed"
    assert s.captures == 1                      # the picture before the crash is kept
    assert 0.0 < s.crash_location[0] < 2.5 and -1 < s.crash_location[1] < 8
    caps = json.loads((run / "flight" / "captures.json").read_text())
    assert len(caps) == 1 and (run / "flight" / caps[0]["image"]).is_file()


def test_fly_refuses_missing_plan(tmp_path, capsys):
    from eval.cli import main

    (tmp_path / "scene").mkdir()
    assert main(["-q", "fly", "--run", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plan.json" in err[0] and "does not exist" in err[0]


def _sortie_run(mini_scene, tmp_path, battery_wh: float = 60.0):
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig
    from sgpg.route.solver import RouteConfig
    from sgpg.route.sorties import BatteryConfig

    run = tmp_path / "run"
    run.mkdir()
    os.symlink(mini_scene, run / "scene")
    cfg = PlanConfig(GeometryConfig(0.03), route=RouteConfig(iterations=5),
                     battery=BatteryConfig(capacity_wh=battery_wh))
    plan(mini_scene, cfg).record.write(run / "plan.json")
    return run


def test_mission_script_flies_every_sortie_from_the_ground(mini_scene, tmp_path):
    from sim.mission import mission_script

    run = _sortie_run(mini_scene, tmp_path)
    rec = PlanRecord.from_json(run / "plan.json")
    ev = mission_script(rec, 0.0, lambda h: np.zeros(3))
    batteries = [k for k, e in enumerate(ev) if e.kind == "battery"]
    assert len(batteries) == len(rec.sorties) >= 2
    for s, start, end in zip(rec.sorties, batteries, batteries[1:] + [len(ev)]):
        chunk = ev[start:end]
        shots = [e.viewpoint.id for e in chunk if e.kind == "shoot"]
        assert shots == list(rec.route[s.route_start:s.route_end])
        flies = [e.point for e in chunk if e.kind == "fly"]
        assert flies[0][2] > 0.3 and flies[-1][2] == pytest.approx(0.3)          # up from and down to the ground
    one = mission_script(rec, 0.0, lambda h: np.zeros(3), sortie=2)
    assert sum(e.kind == "shoot" for e in one) == rec.sorties[1].route_end - rec.sorties[1].route_start
    with pytest.raises(InputError, match="no sortie"):
        mission_script(rec, 0.0, lambda h: np.zeros(3), sortie=len(rec.sorties) + 1)


@pytest.mark.slow
def test_a_simulated_sortie_lands_above_the_reserve(mini_scene, tmp_path):
    run = _sortie_run(mini_scene, tmp_path)
    rec = PlanRecord.from_json(run / "plan.json")
    s = _fly(run, FlightConfig(sortie=2))                    # default realism: wind and gusts on
    planned = rec.sorties[1]
    assert s.status == "ok" and s.captures == planned.route_end - planned.route_start
    (use,) = s.sorties
    assert use["sortie"] == 2 and use["energy_j"] <= planned.budget_j
    assert use["left_share"] > rec.config["battery"]["reserve"]


def test_the_take_off_ground_is_the_world_under_the_hover_point(mini_scene):
    """The simulator starts a flight on the surface below the take-off point (a terrace, a slope), not at the
    scene's ground height; on open ground that is the scene's ground to the millimetre."""
    world = World(mini_scene, egl=False)
    try:
        assert world.ground_below(-20.0, -20.0, 30.0, -99.0) == 0.0
        roof = world.ground_below(-5.0, 3.0, 30.0, -99.0)              # over the block (9.2 m)
        assert 7.5 < roof <= 9.25
        assert world.ground_below(5000.0, 5000.0, 30.0, -99.0) == -99.0   # beyond the world
    finally:
        world.close()


@pytest.mark.slow
def test_a_frame_rendered_in_tiles_is_the_frame_rendered_whole(mini_scene):
    """Tiles are off-centre frusta of the same camera: stitched, they give the same picture (and depth)."""
    from sim.camera import render

    world = World(mini_scene)
    try:
        cam = get_camera("p4rtk_sim")
        cfw = cam_from_world(np.array([14.0, -16.0, 12.0]), np.radians(30.0), np.radians(-40.0))
        whole, zw = render(world, cam, cfw, depth=True)
        tiled, zt = render(world, cam, cfw, depth=True, tile_px=300)          # 4 x 3 tiles, uneven at the edges
        diff = np.abs(whole.astype(int) - tiled.astype(int)).max(axis=2)
        assert (diff <= 2).mean() > 0.999 and whole.mean() > 20
        assert (np.abs(zw - zt) < 1e-3 * zw).mean() > 0.999          # a silhouette pixel may fall either way
    finally:
        world.close()


def test_a_camera_whose_frames_exceed_memory_is_refused():
    from sgpg.geometry.camera import Camera
    from sim.camera import check_frame_memory

    check_frame_memory(get_camera("m300_p1_35"))
    with pytest.raises(InputError, match="frame needs about"):
        check_frame_memory(Camera(200_000, 150_000, 1e5, 1e5, 1e5, 7.5e4, "huge"))


def test_image_effects_do_not_depend_on_their_block_size(monkeypatch):
    """The effects are worked in blocks of rows; the photograph is the one the whole-frame formula gives."""
    import sim.camera as camera
    from sim.params import Realism

    rgb = np.random.default_rng(1).integers(0, 256, (50, 37, 3), dtype=np.uint8)
    r = Realism(exposure_jitter=0.05, light_gradient=0.1, vignetting=0.2, image_noise_sigma=3.0)
    rng = np.random.default_rng(7)                        # the formula for the whole frame, drawn in one go
    y, x = np.mgrid[0:50, 0:37].astype(np.float32)
    xn, yn = (x - 18.5) / 18.5, (y - 25.0) / 25.0
    gain = 1.0 + r.exposure_jitter * rng.standard_normal()
    angle = rng.uniform(0, 2 * np.pi)
    light = 1.0 + r.light_gradient * (np.cos(angle) * xn + np.sin(angle) * yn) / np.sqrt(2)
    img = rgb * (gain * light * (1.0 - r.vignetting * (xn ** 2 + yn ** 2) / 2))[:, :, None]
    img += r.image_noise_sigma * rng.standard_normal(img.shape).astype(np.float32)
    want = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    for rows in (1, 7, 50, 256):
        monkeypatch.setattr(camera, "EFFECT_ROWS", rows)
        got = camera.degrade(rgb, r, np.random.default_rng(7))
        assert got.dtype == np.uint8 and np.array_equal(got, want), rows
    assert np.abs(want.astype(int) - rgb).max() > 5                    # the effects did something
