"""Fly a plan under physics and photograph the scene: `fly(run_dir, config)` writes RUN/flight/.

Mission: take off vertically from the ground under the take-off point, follow the route and its
collision-free legs (a trapezoidal speed profile per straight segment, stopping at each vertex:
the legs are straight climbs and crossings), and at each viewpoint decelerate, hold until settled
(position error and speed under thresholds), turn to the heading, tilt the gimbal and shoot once
settled again; then return, descend and land. Telemetry (time, position, velocity, attitude,
rotor speeds, electrical power, energy) goes to telemetry.csv; each photograph to images/ and an
entry of captures.json. Any contact of the vehicle with the scene outside take-off and landing
aborts the flight with status "crashed" and its location; the images taken so far are kept.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sgpg.camera import Camera
from sgpg.errors import InputError
from sgpg.files import dumps
from sgpg.orientation import decompose
from sim.camera import degrade, render
from sim.control import ControlGains, Controller
from sim.params import Realism, VehicleParams
from sim.vehicle import Vehicle
from sim.world import World

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FlightConfig:
    cruise_speed_ms: float = 5.0
    vertical_speed_ms: float = 2.0
    accel_ms2: float = 1.5
    settle_pos_m: float = 0.05
    settle_vel_ms: float = 0.05
    settle_yaw_deg: float = 0.5
    settle_gimbal_deg: float = 0.3
    settle_hold_s: float = 0.3
    settle_timeout_s: float = 25.0
    yaw_rate_dps: float = 30.0
    timestep_s: float = 1 / 200
    telemetry_hz: float = 10.0
    near_m: float = 0.5
    far_m: float = 300.0
    seed: int = 0
    realism: Realism = field(default_factory=Realism)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    gains: ControlGains = field(default_factory=ControlGains)
    write_depth: bool = False           # debugging only; never used by reconstruction


@dataclass
class FlightSummary:
    status: str
    captures: int
    planned: int
    flight_time_s: float
    energy_j: float
    max_tracking_error_m: float
    mean_tracking_error_m: float
    real_time_factor: float
    render_fps: float
    crash_location: list | None = None
    not_settled: int = 0
    planned_flight_time_s: float | None = None     # the planner's Eq. 6 estimate
    planned_energy_j: float | None = None
    time_ratio_sim_to_plan: float | None = None
    energy_ratio_sim_to_plan: float | None = None


def heading_enu(yaw_deg: float) -> float:
    """Body heading (rad, counter-clockwise from east) of a compass heading (deg clockwise from north)."""
    return np.radians(90.0 - yaw_deg)


def _wrap(a: float) -> float:
    return (a + np.pi) % (2 * np.pi) - np.pi


class _Gust:
    """Ornstein-Uhlenbeck gusts around the steady wind, seeded."""

    def __init__(self, r: Realism, rng: np.random.Generator):
        self.r, self.rng, self.g = r, rng, np.zeros(3)

    def __call__(self, dt: float) -> np.ndarray:
        if self.r.gust_sigma_ms > 0:
            a = dt / self.r.gust_tau_s
            self.g += -a * self.g + self.r.gust_sigma_ms * np.sqrt(2 * a) * self.rng.standard_normal(3) * [1, 1, 0.3]
        return np.asarray(self.r.wind_ms) + self.g


class Flight:
    """One simulated flight; `run()` executes the whole mission."""

    def __init__(self, run_dir: Path, config: FlightConfig = FlightConfig(), progress=None, world: World | None = None):
        self.run_dir = Path(run_dir)
        self.cfg = config
        self.plan = self._read_plan()
        self.camera = Camera.from_dict(self.plan["camera"])
        self.world = world or World(self.run_dir / "scene", timestep=config.timestep_s)
        self.ground_z = float(self.world.meta.get("ground_z", 0.0))
        self.rng = np.random.default_rng(config.seed)
        self.gust = _Gust(config.realism, self.rng)
        home = np.asarray(self.plan["home"], float)
        start = np.array([home[0], home[1], self.ground_z + 0.3])
        self.vehicle = Vehicle(self.world, config.vehicle, start, heading_enu(0.0))
        inertia = np.array(self.world.p.getDynamicsInfo(self.vehicle.body, -1, physicsClientId=self.world.cid)[2])
        self.ctrl = Controller(self.vehicle.mass, inertia, config.gains)
        self.t, self.energy, self.phase = 0.0, 0.0, "takeoff"
        self.heading = heading_enu(0.0)
        self.p_ref, self.v_ref, self.a_ref = start.copy(), np.zeros(3), np.zeros(3)
        self.progress = progress
        self.telemetry: list[list[float]] = []
        self._next_tel = 0.0
        self.captures: list[dict] = []
        self.track_err: list[float] = []
        self.status, self.crash_at = "ok", None
        self.render_time, self.physics_wall, self.physics_sim = 0.0, 0.0, 0.0
        self.not_settled = 0

    def _read_plan(self) -> dict:
        path = self.run_dir / "plan.json"
        if not path.is_file():
            raise InputError(f"{path} does not exist; run `sgpg plan` first")
        plan = json.loads(path.read_text())
        for key in ("camera", "viewpoints", "route", "home"):
            if key not in plan:
                raise InputError(f"{path} lacks {key!r}")
        return plan

    # -- simulation core -----------------------------------------------------------------------
    class Crash(Exception):
        pass

    def _step(self) -> None:
        dt = self.cfg.timestep_s
        st = self.vehicle.state()
        pos, vel, R, om = st
        thrust, torque = self.ctrl(pos, vel, R, om, self.p_ref, self.v_ref, self.a_ref, self.heading, dt)
        w = self.vehicle.rotor_speeds_for(thrust, torque)
        thrusts = self.vehicle.apply(w, self.gust(dt), dt, st)
        self.world.step()
        power = self.cfg.vehicle.electrical_power(thrusts)
        self.energy += power * dt
        self.t += dt
        if self.t >= self._next_tel:
            self._next_tel += 1.0 / self.cfg.telemetry_hz
            roll, pitch, yaw = self.world.p.getEulerFromQuaternion(
                self.world.p.getBasePositionAndOrientation(self.vehicle.body, physicsClientId=self.world.cid)[1])
            self.telemetry.append([self.t, *pos, *vel, roll, pitch, yaw, *self.vehicle.w, power, self.energy, self.phase])
        contacts = self.vehicle.contacts()
        if contacts:
            for c in contacts:
                on_ground = c[5][2] < self.ground_z + 0.35
                if self.phase in ("takeoff", "landing") and on_ground:
                    continue
                self.status = "crashed"
                self.crash_at = list(map(float, c[5]))
                raise Flight.Crash()

    def _run_for(self, seconds: float) -> None:
        t0 = time.perf_counter()
        n = int(round(seconds / self.cfg.timestep_s))
        for _ in range(n):
            self._step()
        self.physics_wall += time.perf_counter() - t0
        self.physics_sim += n * self.cfg.timestep_s

    def _segment(self, a: np.ndarray, b: np.ndarray) -> None:
        """Fly a straight segment a -> b with a trapezoidal speed profile, stopping at b."""
        d = b - a
        L = float(np.linalg.norm(d))
        if L < 1e-6:
            return
        u = d / L
        horiz = np.linalg.norm(d[:2]) / L
        vmax = self.cfg.cruise_speed_ms if horiz > 0.5 else self.cfg.vertical_speed_ms
        acc = self.cfg.accel_ms2
        t_acc = vmax / acc
        if acc * t_acc ** 2 > L:          # triangle profile
            t_acc = np.sqrt(L / acc)
            vmax = acc * t_acc
        t_cruise = (L - acc * t_acc ** 2) / vmax
        T = 2 * t_acc + t_cruise
        dt = self.cfg.timestep_s
        t0_wall = time.perf_counter()
        steps = int(np.ceil(T / dt))
        for k in range(1, steps + 1):
            t = min(k * dt, T)
            if t < t_acc:
                s, v, a_ = 0.5 * acc * t * t, acc * t, acc
            elif t < t_acc + t_cruise:
                s, v, a_ = 0.5 * acc * t_acc ** 2 + vmax * (t - t_acc), vmax, 0.0
            else:
                r = T - t
                s, v, a_ = L - 0.5 * acc * r * r, acc * r, -acc
            self.p_ref, self.v_ref, self.a_ref = a + u * s, u * v, u * a_
            self._step()
        self.p_ref, self.v_ref, self.a_ref = b.copy(), np.zeros(3), np.zeros(3)
        self.physics_wall += time.perf_counter() - t0_wall
        self.physics_sim += steps * dt

    def _turn(self, target_heading: float) -> None:
        """Rotate the heading setpoint at the yaw rate limit."""
        rate = np.radians(self.cfg.yaw_rate_dps) * self.cfg.timestep_s
        while abs(_wrap(target_heading - self.heading)) > 1e-9:
            e = _wrap(target_heading - self.heading)
            self.heading = _wrap(self.heading + float(np.clip(e, -rate, rate)))
            self._step()

    def _settle(self, want_pitch: float | None = None) -> bool:
        """Hold until position, speed, heading (and gimbal) are within thresholds for settle_hold_s."""
        c = self.cfg
        held, waited, dt = 0.0, 0.0, self.cfg.timestep_s
        while waited < c.settle_timeout_s:
            pos, vel, R, _ = self.vehicle.state()
            yaw_err = abs(_wrap(np.arctan2(R[1, 0], R[0, 0]) - self.heading))
            ok = (np.linalg.norm(pos - self.p_ref) < c.settle_pos_m and np.linalg.norm(vel) < c.settle_vel_ms
                  and np.degrees(yaw_err) < c.settle_yaw_deg)
            if ok and want_pitch is not None:
                ok = abs(np.degrees(self.vehicle.gimbal_pitch() - want_pitch)) < c.settle_gimbal_deg
            held = held + dt if ok else 0.0
            if held >= c.settle_hold_s:
                return True
            self._step()
            waited += dt
        return False

    def _capture(self, vp: dict, settled: bool) -> None:
        centre, R_wc = self.vehicle.camera_pose()
        cfw = np.concatenate([R_wc.T, (-R_wc.T @ centre)[:, None]], axis=1)
        t0 = time.perf_counter()
        out = render(self.world, self.camera, cfw, self.cfg.near_m, self.cfg.far_m, depth=self.cfg.write_depth)
        self.render_time += time.perf_counter() - t0
        rgb = out[0] if self.cfg.write_depth else out
        rgb = degrade(rgb, self.cfg.realism, self.rng)
        k = len(self.captures)
        name = f"images/{k:04d}.png"
        cv2.imwrite(str(self.flight_dir / name), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        if self.cfg.write_depth:
            np.save(self.flight_dir / "depth_debug" / f"{k:04d}.npy", out[1].astype(np.float32))
        yaw, pitch, roll = decompose(R_wc)
        noise = self.rng.standard_normal(3) * np.asarray(self.cfg.realism.rtk_sigma_m)
        err = float(np.linalg.norm(centre - np.asarray(vp["position"])))
        self.track_err.append(err)
        self.captures.append({
            "image": name, "viewpoint_id": vp["id"], "position_commanded": vp["position"],
            "position_actual": centre, "position_reported": centre + noise, "cam_from_world": cfw,
            "yaw_deg": float(np.degrees(yaw)), "pitch_deg": float(np.degrees(pitch)),
            "roll_deg": float(np.degrees(roll)), "yaw_commanded_deg": vp["yaw_deg"],
            "pitch_commanded_deg": vp["pitch_deg"], "t_s": self.t, "energy_j": self.energy,
            "settled": settled, "position_error_m": err})

    # -- mission --------------------------------------------------------------------------------
    def run(self, out: Path | None = None) -> FlightSummary:
        self.flight_dir = Path(out) if out else self.run_dir / "flight"
        (self.flight_dir / "images").mkdir(parents=True, exist_ok=True)
        if self.cfg.write_depth:
            (self.flight_dir / "depth_debug").mkdir(exist_ok=True)
        plan = self.plan
        vps = {v["id"]: v for v in plan["viewpoints"]}
        home = np.asarray(plan["home"], float)
        legs = plan.get("legs") or [[] for _ in range(len(plan["route"]) + 1)]
        try:
            self._run_for(0.5)
            self._segment(self.p_ref.copy(), home)
            self.phase = "mission"
            cur = home
            for k, vid in enumerate(plan["route"]):
                vp = vps[vid]
                for p in legs[k]:
                    self._segment(cur, np.asarray(p, float))
                    cur = np.asarray(p, float)
                # the body goes where its camera centre will be on the viewpoint after the turn
                target = np.asarray(vp["position"], float) - self.vehicle.camera_offset(heading_enu(vp["yaw_deg"]))
                self._segment(cur, target)
                cur = target
                self._turn(heading_enu(vp["yaw_deg"]))
                self.vehicle.set_gimbal_pitch(np.radians(vp["pitch_deg"]))
                settled = self._settle(np.radians(vp["pitch_deg"]))
                self.not_settled += not settled
                self._capture(vp, settled)
                if self.progress:
                    self.progress(k + 1, len(plan["route"]), "viewpoints")
            for p in legs[len(plan["route"])] if len(legs) > len(plan["route"]) else []:
                self._segment(cur, np.asarray(p, float))
                cur = np.asarray(p, float)
            self._segment(cur, home)
            self.phase = "landing"
            self._segment(home, np.array([home[0], home[1], self.ground_z + 0.3]))
            self._run_for(1.0)
        except Flight.Crash:
            log.error("crashed at %s after %d captures", np.round(self.crash_at, 2).tolist(), len(self.captures))
        self._write()
        return self.summary()

    def summary(self) -> FlightSummary:
        n_render = max(len(self.captures), 1)
        m = self.plan.get("metrics", {})
        pt, pe = m.get("flight_time_s"), m.get("energy_j")
        return FlightSummary(
            self.status, len(self.captures), len(self.plan["route"]), self.t, self.energy,
            float(max(self.track_err, default=0.0)), float(np.mean(self.track_err)) if self.track_err else 0.0,
            self.physics_sim / max(self.physics_wall, 1e-9), n_render / max(self.render_time, 1e-9),
            self.crash_at, self.not_settled, pt, pe, self.t / pt if pt else None, self.energy / pe if pe else None)

    def _write(self) -> None:
        d = self.flight_dir
        tmp = d / "captures.json.tmp"
        tmp.write_text(dumps(self.captures))
        os.replace(tmp, d / "captures.json")
        with open(d / "telemetry.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "w0", "w1", "w2", "w3",
                        "power_w", "energy_j", "phase"])
            for row in self.telemetry:
                w.writerow([f"{v:.5f}" if isinstance(v, float) else v for v in row])
        (d / "summary.json").write_text(dumps(asdict(self.summary())))


def fly(run_dir: Path, config: FlightConfig = FlightConfig(), progress=None, overwrite: bool = False) -> FlightSummary:
    """Fly RUN/plan.json in RUN/scene and write RUN/flight/ (replacing it only with `overwrite`)."""
    run_dir = Path(run_dir)
    out = run_dir / "flight"
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise InputError(f"{out} exists (pass --overwrite to fly again)")
    if out.exists():
        import shutil

        shutil.rmtree(out)
    flight = Flight(run_dir, config, progress)
    try:
        return flight.run()
    finally:
        flight.world.close()
