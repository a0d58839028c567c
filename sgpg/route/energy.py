"""UAV energy and time model (Eq. 6, section 3.3).

    P_drag = 1/2 C_D A D v^3,         Q_drag = P_drag T_drag   (T_drag: time moving)
    P_lift = W^(3/2) / sqrt(2 D B),   Q_lift = P_lift T_lift   (T_lift: take-off to landing)

with the paper's assumptions: constant air density, constant cruise speed (no acceleration
phases), climbing work returned on descent (gravity is conservative), and heading/gimbal changes
made while hovering, their time counted in T_lift. A leg from viewpoint a to b costs
(P_lift + P_drag) |b - a| / v + P_lift t_stop(a, b), with t_stop the photo stop at b: the turn, then the
gimbal, then a settle wait and the shot (sgpg.route.stops, the model the mission files and the
simulator share).

Default parameters: a DJI M300 RTK class vehicle (`M300`):
- mass 6.3 kg with two TB60 batteries, no payload (DJI M300 RTK specifications); 9.0 kg is its
  maximum take-off mass. We use 6.3 + 0.8 kg (a Zenmuse P1 with lens) = 7.1 kg;
- rotor disc B: four 21-inch (0.533 m) propellers, 4 pi 0.2667^2 = 0.894 m^2 (specifications);
- frontal area A = 0.20 m^2: the body is 0.81 x 0.67 x 0.43 m unfolded, without propellers; the
  area of its side profile minus the open frame is our estimate;
- drag coefficient C_D = 1.0: a bluff body at low Reynolds numbers (assumption);
- air density D = 1.225 kg/m^3 (ISA sea level);
- cruise speed 5 m/s: a common photogrammetry speed that keeps waypoint stops short (assumption);
- heading rate 30 deg/s and gimbal rate 60 deg/s, turned one after the other (as the clients run a
  stop's actions): the paper takes its hover-angle-time relation from [30] without numbers; these
  are conservative rates for an M300 in a waypoint mission (assumption);
- settle and shoot: see `UAVParams.settle_s` and `shoot_s` (the settle wait measured in the simulator).
P_lift here is the ideal induced power of momentum theory, so absolute energies are lower than a
real battery would deliver (no figure of merit, no avionics); the simulator reports both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.constants import AIR_DENSITY, GRAVITY
from sgpg.errors import InputError
from sgpg.options import opt
from sgpg.route.stops import FIRST_TURN_DEG, angle_diff_deg, stop_seconds  # noqa: F401 (angle_diff_deg: re-export)

# The settle wait after the turn and the gimbal. The simulator's settle rule (sim.config: 5 cm, 5 cm/s, 0.5 deg
# heading, 0.3 deg gimbal, held 0.3 s) is met within it at most stops in wind and gusts: see
# bench/results/stops.json (python -m bench.micro.stops). The shot hold: a Zenmuse P1's shortest interval
# between photos is 0.7 s (DJI specifications); 1 s lets the trigger land before the vehicle moves.
SETTLE_S = 4.5
SHOOT_S = 1.0


@dataclass(frozen=True)
class UAVParams:
    mass_kg: float = opt(7.1, "take-off mass W/g, kg (M300 RTK with two TB60 and a Zenmuse P1)")
    rotor_area_m2: float = opt(0.894, "rotor disc area B, m^2 (four 21-inch propellers)")
    frontal_area_m2: float = opt(0.20, "frontal area A, m^2")
    drag_coefficient: float = opt(1.0, "drag coefficient C_D")
    air_density: float = opt(AIR_DENSITY, "air density D, kg/m^3")
    cruise_speed_ms: float = opt(5.0, "cruise speed between viewpoints, m/s (also the exported mission speed)")
    yaw_rate_dps: float = opt(30.0, "heading rate while hovering, deg/s")
    gimbal_rate_dps: float = opt(60.0, "gimbal pitch rate, deg/s")
    settle_s: float = opt(SETTLE_S, "wait at each photo stop after the turn and the gimbal, before the shot, s (the "
                          "QGC NAV_DELAY, DJI hover and Litchi stay of every file; the simulator waits it too)",
                          flag="settle")
    shoot_s: float = opt(SHOOT_S, "hold after the shutter before moving on, s", flag="shoot-hold")
    vertical_speed_ms: float = opt(2.0, "speed of mostly vertical segments (take-off, landing, transit climbs), m/s; "
                                   "used to size sorties, not by the route")

    def __post_init__(self):
        for name, hi in (("settle_s", 60.0), ("shoot_s", 30.0)):
            if not 0.0 <= getattr(self, name) <= hi:
                raise InputError(f"uav.{name} must be within [0, {hi:g}] s, got {getattr(self, name)}")
        for name in ("yaw_rate_dps", "gimbal_rate_dps", "cruise_speed_ms", "vertical_speed_ms"):
            if not getattr(self, name) > 0:
                raise InputError(f"uav.{name} must be positive, got {getattr(self, name)}")

    @property
    def weight_n(self) -> float:
        return self.mass_kg * GRAVITY

    @property
    def p_lift_w(self) -> float:
        return self.weight_n ** 1.5 / np.sqrt(2.0 * self.air_density * self.rotor_area_m2)

    @property
    def p_drag_w(self) -> float:
        return 0.5 * self.drag_coefficient * self.frontal_area_m2 * self.air_density * self.cruise_speed_ms ** 3


M300 = UAVParams()


def turn_time(dyaw_deg: np.ndarray, dpitch_deg: np.ndarray, uav: UAVParams = M300) -> np.ndarray:
    """Hover time (s) of photo stops turning by dyaw and tilting by dpitch (sgpg.route.stops)."""
    return stop_seconds(np.asarray(dyaw_deg, float), np.asarray(dpitch_deg, float), uav)


def leg_cost(length_m: np.ndarray, dyaw_deg: np.ndarray, dpitch_deg: np.ndarray,
             uav: UAVParams = M300) -> tuple[np.ndarray, np.ndarray]:
    """(energy J, time s) of legs of the given length followed by a turn and a shot."""
    t_move = np.asarray(length_m, float) / uav.cruise_speed_ms
    t_hover = turn_time(dyaw_deg, dpitch_deg, uav)
    energy = (uav.p_lift_w + uav.p_drag_w) * t_move + uav.p_lift_w * t_hover
    return energy, t_move + t_hover


@dataclass(frozen=True)
class PathCost:
    length_m: float
    time_s: float
    energy_j: float
    moving_s: float
    hover_s: float


def path_cost(points: np.ndarray, yaw_deg: np.ndarray, pitch_deg: np.ndarray, shots: np.ndarray,
              uav: UAVParams = M300) -> PathCost:
    """Totals along a polyline of points (n, 3) with headings/pitches; shots (n,) bool marks photo stops
    (intermediate detour points only pass through: no turn, no settle). The first stop is sized as a
    sortie's first (sgpg.route.stops.FIRST_TURN_DEG)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    moving = float(seg.sum() / uav.cruise_speed_ms)
    stops = np.flatnonzero(shots)
    hover = 0.0
    if len(stops):
        dy = angle_diff_deg(yaw_deg[stops][1:], yaw_deg[stops][:-1])
        dp = np.abs(np.diff(pitch_deg[stops]))
        hover = float(turn_time(np.r_[FIRST_TURN_DEG, dy], np.r_[pitch_deg[stops][0], dp], uav).sum())
    t_lift = moving + hover
    energy = uav.p_lift_w * t_lift + uav.p_drag_w * moving
    return PathCost(float(seg.sum()), t_lift, energy, moving, hover)


def segment_speeds(points: np.ndarray, uav: UAVParams = M300) -> np.ndarray:
    """(n - 1,) speed of each segment of a polyline: cruise when mostly horizontal, else the vertical
    speed (the simulator's rule)."""
    d = np.diff(np.asarray(points, float).reshape(-1, 3), axis=0)
    length = np.linalg.norm(d, axis=1)
    horizontal = np.linalg.norm(d[:, :2], axis=1) > 0.5 * length
    return np.where(horizontal, uav.cruise_speed_ms, uav.vertical_speed_ms)


def moving_energy(points: np.ndarray, uav: UAVParams = M300) -> tuple[float, float]:
    """(energy J, time s) of flying a polyline (n, 3) at `segment_speeds`, Eq. 6's powers at each speed."""
    pts = np.asarray(points, float).reshape(-1, 3)
    if len(pts) < 2:
        return 0.0, 0.0
    length = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    v = segment_speeds(pts, uav)
    t = length / v
    p_drag = 0.5 * uav.drag_coefficient * uav.frontal_area_m2 * uav.air_density * v ** 3
    return float(((uav.p_lift_w + p_drag) * t).sum()), float(t.sum())
