"""The physics and contact loop: one controlled vehicle in one world, stepped at a fixed time step.

`Physics` owns the time, the energy drawn, the flight phase and the controller's references, and
offers the motions a mission is made of: hold, a straight segment with a trapezoidal speed profile
(stopping at its end), a heading turn at the yaw rate limit, and settling (position, speed, heading
and gimbal within thresholds for a hold time). Every step checks contacts: any contact outside
take-off and landing on the ground raises `Crash` with its location.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from sim.control import Controller
from sim.params import Realism, VehicleParams


class Crash(Exception):
    def __init__(self, location: list[float]):
        super().__init__(f"contact at {np.round(location, 2).tolist()}")
        self.location = location


@dataclass(frozen=True)
class Motion:
    """Speeds and settle thresholds of the mission's motions."""
    cruise_speed_ms: float
    vertical_speed_ms: float
    accel_ms2: float
    yaw_rate_dps: float
    settle_pos_m: float
    settle_vel_ms: float
    settle_yaw_deg: float
    settle_gimbal_deg: float
    settle_hold_s: float


def wrap(a: float) -> float:
    return (a + np.pi) % (2 * np.pi) - np.pi


class Gust:
    """Ornstein-Uhlenbeck gusts around the steady wind, seeded."""

    def __init__(self, r: Realism, rng: np.random.Generator):
        self.r, self.rng, self.g = r, rng, np.zeros(3)

    def __call__(self, dt: float) -> np.ndarray:
        if self.r.gust_sigma_ms > 0:
            a = dt / self.r.gust_tau_s
            self.g += -a * self.g + self.r.gust_sigma_ms * np.sqrt(2 * a) * self.rng.standard_normal(3) * [1, 1, 0.3]
        return np.asarray(self.r.wind_ms) + self.g


def trapezoid(L: float, vmax: float, acc: float) -> tuple[float, float, float, float]:
    """(t_acc, t_cruise, T, vmax) of a rest-to-rest profile over L (a triangle when L is short)."""
    t_acc = vmax / acc
    if acc * t_acc ** 2 > L:
        t_acc = np.sqrt(L / acc)
        vmax = acc * t_acc
    t_cruise = (L - acc * t_acc ** 2) / vmax
    return t_acc, t_cruise, 2 * t_acc + t_cruise, vmax


class Physics:
    def __init__(self, world, vehicle, controller: Controller, params: VehicleParams, gust: Gust, timestep_s: float,
                 motion: Motion, start: np.ndarray, on_step=None):
        self.world, self.vehicle, self.ctrl, self.params, self.gust = world, vehicle, controller, params, gust
        self.dt, self.motion, self.on_step = timestep_s, motion, on_step
        self.t, self.energy, self.phase = 0.0, 0.0, "takeoff"
        self.heading = 0.0
        self.p_ref, self.v_ref, self.a_ref = start.copy(), np.zeros(3), np.zeros(3)
        self.ground_z = float(world.meta.get("ground_z", 0.0))
        self.wall, self.sim_s = 0.0, 0.0

    def step(self) -> None:
        st = self.vehicle.state()
        pos, vel, R, om = st
        thrust, torque = self.ctrl(pos, vel, R, om, self.p_ref, self.v_ref, self.a_ref, self.heading, self.dt)
        thrusts = self.vehicle.apply(self.vehicle.rotor_speeds_for(thrust, torque), self.gust(self.dt), self.dt, st)
        self.world.step()
        power = self.params.electrical_power(thrusts)
        self.energy += power * self.dt
        self.t += self.dt
        if self.on_step is not None:
            self.on_step(self, pos, vel, power)
        for c in self.vehicle.contacts():
            on_ground = c[5][2] < self.ground_z + 0.35
            if self.phase in ("takeoff", "landing") and on_ground:
                continue
            raise Crash(list(map(float, c[5])))

    def _timed(self, n: int, body) -> None:
        t0 = time.perf_counter()
        for k in range(n):
            body(k)
            self.step()
        self.wall += time.perf_counter() - t0
        self.sim_s += n * self.dt

    def hold(self, seconds: float) -> None:
        self._timed(int(round(seconds / self.dt)), lambda k: None)

    def _yaw_toward(self, target: float | None, rate_dps: float | None) -> bool:
        """Move the heading setpoint one step toward `target` (rad) at the rate; True once it is there."""
        if target is None:
            return True
        rate = np.radians(rate_dps or self.motion.yaw_rate_dps) * self.dt
        e = wrap(target - self.heading)
        self.heading = wrap(self.heading + float(np.clip(e, -rate, rate)))
        return abs(e) <= rate

    def segment(self, a: np.ndarray, b: np.ndarray, heading_to: float | None = None) -> None:
        """Fly a straight segment a -> b with a trapezoidal speed profile, stopping at b; with `heading_to`
        (rad) the heading setpoint turns toward it on the way at the yaw rate (a client's turn along the leg)."""
        d = b - a
        L = float(np.linalg.norm(d))
        if L < 1e-6:
            return
        u = d / L
        m = self.motion
        vmax = m.cruise_speed_ms if np.linalg.norm(d[:2]) / L > 0.5 else m.vertical_speed_ms
        acc = m.accel_ms2
        t_acc, t_cruise, T, vmax = trapezoid(L, vmax, acc)

        def reference(k: int) -> None:
            t = min((k + 1) * self.dt, T)
            if t < t_acc:
                s, v, a_ = 0.5 * acc * t * t, acc * t, acc
            elif t < t_acc + t_cruise:
                s, v, a_ = 0.5 * acc * t_acc ** 2 + vmax * (t - t_acc), vmax, 0.0
            else:
                r = T - t
                s, v, a_ = L - 0.5 * acc * r * r, acc * r, -acc
            self.p_ref, self.v_ref, self.a_ref = a + u * s, u * v, u * a_
            self._yaw_toward(heading_to, None)

        self._timed(int(np.ceil(T / self.dt)), reference)
        self.p_ref, self.v_ref, self.a_ref = b.copy(), np.zeros(3), np.zeros(3)

    def turn(self, target_heading: float, rate_dps: float | None = None) -> None:
        """Rotate the heading setpoint at the yaw rate limit (or `rate_dps`)."""
        while abs(wrap(target_heading - self.heading)) > 1e-9:
            self._yaw_toward(target_heading, rate_dps)
            self.step()

    def hold_turning(self, seconds: float, target_heading: float | None, rate_dps: float | None,
                     on_reached=None) -> float | None:
        """Hold for `seconds` while the heading setpoint turns toward a target (rad), calling on_reached() once it
        is there; the time it got there, or None if the hold ended first (a wait that runs a turn, as
        ArduPilot's NAV_DELAY runs CONDITION_YAW and then the commands held back behind it)."""
        reached = None
        for k in range(int(round(seconds / self.dt))):
            if reached is None and self._yaw_toward(target_heading, rate_dps):
                reached = k * self.dt
                if on_reached is not None:
                    on_reached()
            self.step()
        return reached

    def steady(self, want_pitch: float | None = None) -> bool:
        """The settle rule's thresholds met now (position, speed, heading and gimbal; not held)."""
        m = self.motion
        pos, vel, R, _ = self.vehicle.state()
        ok = (np.linalg.norm(pos - self.p_ref) < m.settle_pos_m and np.linalg.norm(vel) < m.settle_vel_ms
              and np.degrees(abs(wrap(np.arctan2(R[1, 0], R[0, 0]) - self.heading))) < m.settle_yaw_deg)
        if ok and want_pitch is not None:
            ok = abs(np.degrees(self.vehicle.gimbal_pitch() - want_pitch)) < m.settle_gimbal_deg
        return bool(ok)

    def wait_gimbal(self, want_pitch: float, timeout_s: float = 10.0) -> bool:
        """Hold until the camera's pitch is within the settle rule's gimbal threshold of `want_pitch` (rad)."""
        for _ in range(int(round(timeout_s / self.dt))):
            if abs(np.degrees(self.vehicle.gimbal_pitch() - want_pitch)) < self.motion.settle_gimbal_deg:
                return True
            self.step()
        return False

    def settle(self, seconds: float, want_pitch: float | None = None) -> float | None:
        """Hold for `seconds` (the stop's fixed wait, as a mission file commands it) while watching the settle
        rule: position, speed, heading (and gimbal) within thresholds for the hold time. Returns when the rule
        was first met (s into the wait), or None if it was not met by the end."""
        m = self.motion
        held, waited, met = 0.0, 0.0, None
        for _ in range(int(round(seconds / self.dt))):
            ok = self.steady(want_pitch)
            held = held + self.dt if ok else 0.0
            if met is None and held >= m.settle_hold_s:
                met = waited
            self.step()
            waited += self.dt
        return met
