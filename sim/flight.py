"""Fly a plan under physics and photograph the scene: `fly(plan, scene_dir, flight_dir, config)`.

Wiring only: the mission script (sim.mission) says what to do, the physics loop (sim.physics) does
it, the recorder (sim.recorder) keeps telemetry and photographs, the camera (sim.camera) renders.
Any contact of the vehicle with the scene outside take-off and landing ends the flight with status
"crashed" and its location; the images taken so far are kept and listed.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sgpg.contract.records import PlanRecord
from sgpg.contract.summaries import FlightSummary
from sgpg.geometry.camera import Camera
from sim.camera import check_frame_memory, degrade, render
from sim.config import FlightConfig
from sim.control import Controller
from sim.georef import RtkError
from sim.lens import apply, distortion_maps, get_lens
from sim.mission import mission_script, start_position
from sim.physics import Crash, Gust, Motion, Physics
from sim.recorder import Recorder
from sim.vehicle import Vehicle
from sim.world import World

log = logging.getLogger(__name__)


def motion(cfg: FlightConfig, plan: PlanRecord) -> Motion:
    uav = plan.config.get("uav", {})
    cruise = cfg.cruise_speed_ms if cfg.cruise_speed_ms is not None else float(uav.get("cruise_speed_ms", 5.0))
    yaw_rate = cfg.yaw_rate_dps if cfg.yaw_rate_dps is not None else float(uav.get("yaw_rate_dps", 30.0))
    return Motion(cruise, cfg.vertical_speed_ms, cfg.accel_ms2, yaw_rate, cfg.settle_pos_m, cfg.settle_vel_ms,
                  cfg.settle_yaw_deg, cfg.settle_gimbal_deg, cfg.settle_hold_s)


class Shutter:
    """Renders, degrades and records one photograph at the vehicle's camera pose."""

    def __init__(self, world, vehicle, camera: Camera, cfg: FlightConfig, rng, recorder: Recorder):
        self.world, self.vehicle, self.camera, self.cfg, self.rng, self.rec = world, vehicle, camera, cfg, rng, recorder
        self.realism = cfg.effective_realism()
        self.rtk = RtkError(self.realism, rng)
        self.seconds = 0.0
        if not cfg.poses_only:
            check_frame_memory(camera)
        self.lens = get_lens(cfg.lens)
        self.maps = None if self.lens is None or cfg.poses_only else distortion_maps(camera, self.lens)

    def __call__(self, vp, physics: Physics, settled: bool, timing: dict) -> None:
        import time

        centre, R_wc = self.vehicle.camera_pose()
        _, velocity, body, _ = self.vehicle.state()
        if self.cfg.poses_only:
            noise = self.rtk.reported(centre, velocity, physics.t, body) - centre
            self.rec.photo(None, None, vp, centre, R_wc, noise, physics.t, physics.energy, settled, timing)
            return
        cfw = np.concatenate([R_wc.T, (-R_wc.T @ centre)[:, None]], axis=1)
        t0 = time.perf_counter()
        canvas = self.camera if self.maps is None else self.maps[2]
        out = render(self.world, canvas, cfw, self.cfg.near_m, self.cfg.far_m, depth=self.cfg.write_depth)
        rgb, depth = (out[0], out[1]) if self.cfg.write_depth else (out, None)
        if self.maps is not None:                 # the pinhole canvas seen through the lens
            rgb = apply(rgb, self.maps)
            depth = None if depth is None else apply(depth, self.maps, "nearest")
        self.seconds += time.perf_counter() - t0
        rgb = degrade(rgb, self.realism, self.rng)
        noise = self.rtk.reported(centre, velocity, physics.t, body) - centre     # drawn after the image's effects
        self.rec.photo(rgb, depth, vp, centre, R_wc, noise, physics.t, physics.energy, settled, timing)


class Batteries:
    """Energy and time drawn from each battery (one per sortie flown)."""

    def __init__(self):
        self.marks: list[tuple[int, float, float]] = []     # (sortie, energy J, time s) at the swap

    def swap(self, sortie: int, physics: Physics) -> None:
        self.marks.append((sortie, physics.energy, physics.t))

    def used(self, physics: Physics) -> list[dict]:
        ends = [(e, t) for _, e, t in self.marks[1:]] + [(physics.energy, physics.t)]
        return [{"sortie": k, "energy_j": e1 - e0, "flight_time_s": t1 - t0}
                for (k, e0, t0), (e1, t1) in zip(self.marks, ends)]


def _execute(script, physics: Physics, vehicle, shutter: Shutter, progress, n_views: int,
             batteries: Batteries) -> int:
    """Run the mission events; returns how many shots were not settled."""
    cur = physics.p_ref.copy()
    not_settled = shots = 0
    t_arrive = t_gimbal = 0.0
    met, st = None, None
    for ev in script:
        if ev.kind == "battery":
            batteries.swap(int(ev.value), physics)
            shutter.rtk.new_fix()
        elif ev.kind == "hold":
            physics.hold(ev.value)
        elif ev.kind == "fly":
            physics.segment(cur, ev.point)
            cur = ev.point
        elif ev.kind == "turn":
            t_arrive = physics.t
            physics.turn(ev.value)
        elif ev.kind == "gimbal":
            t_gimbal = physics.t
            vehicle.set_gimbal_pitch(ev.value)
        elif ev.kind == "phase":
            physics.phase = ev.label
        elif ev.kind == "settle":
            met, st = physics.settle(ev.value, np.radians(ev.viewpoint.pitch_deg)), ev.stop
        elif ev.kind == "shoot":
            not_settled += met is None
            shutter(ev.viewpoint, physics, met is not None, {"arrival_to_shot_s": physics.t - t_arrive,
                                                             "gimbal_to_shot_s": physics.t - t_gimbal,
                                                             "gimbal_to_settled_s": met, "gimbal_s": st.gimbal_s,
                                                             "settle_s": st.settle_s})
            shots += 1
            if progress:
                progress(shots, n_views, "viewpoints")
    return not_settled


def flight_extent(plan: PlanRecord) -> np.ndarray:
    """(2, 2) xy min and max of the viewpoints, legs and home of a plan."""
    pts = [np.asarray(plan.home, float).reshape(1, 3)] + [np.asarray(v.position, float).reshape(1, 3) for v in plan.viewpoints]
    pts += [np.asarray(leg, float).reshape(-1, 3) for leg in plan.legs if len(leg)]
    pts += [np.asarray(s.transit_in, float).reshape(-1, 3) for s in plan.sorties]
    pts += [np.asarray(s.transit_out, float).reshape(-1, 3) for s in plan.sorties]
    xy = np.concatenate(pts)[:, :2]
    return np.array([xy.min(axis=0), xy.max(axis=0)])


@dataclass
class Rig:
    """A world with the vehicle on the ground under the plan's take-off point, its physics, recorder and shutter."""
    world: World
    vehicle: Vehicle
    physics: Physics
    recorder: Recorder
    shutter: Shutter
    ground_z: float


def rig(plan: PlanRecord, scene_dir: Path, flight_dir: Path, config: FlightConfig) -> Rig:
    """Set up a flight (the caller closes rig.world)."""
    camera = Camera.from_dict(plan.camera)
    rng = np.random.default_rng(config.seed)
    world = World(Path(scene_dir), timestep=config.timestep_s, surroundings=config.surroundings,
                  flight_extent=flight_extent(plan))
    try:
        home = np.asarray(plan.home, float)          # the take-off point's own ground, not the scene's height
        ground_z = world.ground_below(home[0], home[1], home[2], float(world.meta.get("ground_z", 0.0)))
        start = start_position(plan, ground_z)
        vehicle = Vehicle(world, config.vehicle, start, np.radians(90.0))
        inertia = np.array(world.p.getDynamicsInfo(vehicle.body, -1, physicsClientId=world.cid)[2])
        rec = Recorder(flight_dir, config.telemetry_hz, config.write_depth)
        physics = Physics(world, vehicle, Controller(vehicle.mass, inertia, config.gains), config.vehicle,
                          Gust(config.effective_realism(), rng), config.timestep_s, motion(config, plan), start,
                          rec.on_step)
        physics.heading = np.radians(90.0)
        physics.ground_z = ground_z
        return Rig(world, vehicle, physics, rec, Shutter(world, vehicle, camera, config, rng, rec), ground_z)
    except BaseException:
        world.close()
        raise


def fly(plan: PlanRecord, scene_dir: Path, flight_dir: Path, config: FlightConfig = FlightConfig(),
        progress=None) -> FlightSummary:
    """Fly `plan` in the scene and write flight_dir/ (images, captures.json, telemetry.csv, summary.json)."""
    r = rig(plan, scene_dir, flight_dir, config)
    try:
        status, crash_at, not_settled = "ok", None, 0
        script = mission_script(plan, r.ground_z, r.vehicle.camera_offset, config.sortie)
        batteries = Batteries()
        try:
            not_settled = _execute(script, r.physics, r.vehicle, r.shutter, progress,
                                   sum(ev.kind == "shoot" for ev in script), batteries)
        except Crash as c:
            status, crash_at = "crashed", c.location
            log.error("crashed at %s after %d captures", np.round(crash_at, 2).tolist(), len(r.recorder.captures))
        summary = _summary(plan, r.physics, r.recorder, r.shutter, status, crash_at, not_settled,
                           batteries.used(r.physics), sum(ev.kind == "shoot" for ev in script), config.sortie is None)
        r.recorder.write(summary)
        if config.gcp.count:
            _ground_control(r, flight_dir, config)
        return summary
    finally:
        r.world.close()


def _ground_control(r: Rig, flight_dir: Path, config: FlightConfig) -> None:
    """Lay, survey and mark the ground control points of the site (sim.gcp) into flight_dir/gcp.json."""
    from sgpg.contract.paths import FlightFiles
    from sim.gcp import write_gcps

    scene = r.world.scene
    b = scene.raw["bounds"]
    area = np.asarray(scene.area.targets if scene.area is not None else [b["min"][:2], b["max"][:2]], float)
    write_gcps(FlightFiles(flight_dir).gcp_json, r.world, r.recorder.captures, r.shutter.camera, r.shutter.lens, area,
               r.ground_z, float(b["max"][2]) + 10.0, config.gcp, config.seed,
               [o["footprint"] for o in scene.raw.get("objects", []) if o.get("footprint")])


def _sortie_use(plan: PlanRecord, used: list[dict]) -> list[dict]:
    """Each battery's use next to what the plan budgeted for its sortie."""
    planned = {s.id: s for s in plan.sorties}
    out = []
    for u in used:
        s = planned.get(u["sortie"])
        if s is not None:
            u = u | {"planned_energy_j": s.energy_j, "budget_j": s.budget_j,
                     "battery_j": s.budget_j / max(1.0 - plan.config.get("battery", {}).get("reserve", 0.25), 1e-9),
                     "energy_ratio_to_planned": u["energy_j"] / max(s.energy_j, 1e-9)}
            u["left_share"] = 1.0 - u["energy_j"] / u["battery_j"]
        out.append(u)
    return out


def _summary(plan: PlanRecord, physics: Physics, rec: Recorder, shutter: Shutter, status, crash_at,
             not_settled, used: list[dict], planned: int, whole: bool) -> FlightSummary:
    m = plan.metrics
    pt, pe = (m.get("flight_time_s"), m.get("energy_j")) if whole else (None, None)
    n = max(len(rec.captures), 1)
    return FlightSummary(
        status=status, captures=len(rec.captures), planned=planned, flight_time_s=physics.t, energy_j=physics.energy,
        max_tracking_error_m=float(max(rec.track_err, default=0.0)),
        mean_tracking_error_m=float(np.mean(rec.track_err)) if rec.track_err else 0.0,
        real_time_factor=physics.sim_s / max(physics.wall, 1e-9), render_fps=n / max(shutter.seconds, 1e-9),
        crash_location=crash_at, not_settled=not_settled, planned_flight_time_s=pt, planned_energy_j=pe,
        time_ratio_sim_to_plan=physics.t / pt if pt else None,
        energy_ratio_sim_to_plan=physics.energy / pe if pe else None, sorties=_sortie_use(plan, used),
        lens=None if shutter.lens is None else shutter.lens.to_dict(shutter.camera))


def with_realism(cfg: FlightConfig, **changes) -> FlightConfig:
    """A copy of `cfg` with some realism fields changed."""
    return replace(cfg, realism=replace(cfg.realism, **changes))
