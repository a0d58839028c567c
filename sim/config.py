"""The flight stage's config: motion, settle rule (watched), renderer, realism, vehicle and controller."""

from __future__ import annotations

from dataclasses import dataclass

from sgpg.errors import InputError
from sgpg.options import opt
from sim.control import ControlGains
from sim.gcp import GcpConfig
from sim.params import Realism, VehicleParams
from sim.surroundings import SurroundingsConfig


@dataclass(frozen=True)
class FlightConfig:
    cruise_speed_ms: float | None = opt(None, "cruise speed, m/s (default: the plan's vehicle, plan.json config.uav)")
    vertical_speed_ms: float = opt(2.0, "speed of mostly vertical segments, m/s")
    accel_ms2: float = opt(1.5, "acceleration of the speed profile, m/s^2")
    settle_pos_m: float = opt(0.05, "settled: position error below this, m")
    settle_vel_ms: float = opt(0.05, "settled: speed below this, m/s")
    settle_yaw_deg: float = opt(0.5, "settled: heading error below this, deg")
    settle_gimbal_deg: float = opt(0.3, "settled: gimbal pitch error below this, deg")
    settle_hold_s: float = opt(0.3, "settled: all of the above for this long, s (the rule is watched during each "
                               "stop's fixed wait, uav.settle_s, and a shot taken before it held counts as not settled)")
    yaw_rate_dps: float | None = opt(None, "heading rate, deg/s (default: the plan's vehicle)")
    timestep_s: float = opt(1 / 100, "physics and control time step, s (100 Hz: 5 cm per step at the 5 m/s cruise, "
                            "well under the airframe's size; against 200 Hz on mini: a third less flight time, tracking "
                            "error and energy within 1.5%)")
    telemetry_hz: float = opt(10.0, "telemetry rate, Hz")
    near_m: float = opt(0.5, "renderer's near plane, m")
    far_m: float = opt(4000.0, "renderer's far plane, m (beyond the 3 km of ground the surroundings lay out)")
    seed: int = opt(0, "seed of wind gusts, position noise and image effects", flag="flight-seed", metavar="N")
    clean: bool = opt(False, "fly without wind, noise or lighting effects (idealised; overrides the realism options)",
                      flag="clean")
    realism: Realism = opt(factory=Realism, help="wind, noise and image effects")
    surroundings: SurroundingsConfig = opt(factory=SurroundingsConfig, help="the world beyond the site")
    gcp: GcpConfig = opt(factory=GcpConfig, help="ground control points (sim.gcp)")
    vehicle: VehicleParams = opt(factory=VehicleParams, help="simulated vehicle")
    gains: ControlGains = opt(factory=ControlGains, help="flight controller")
    sortie: int | None = opt(None, "fly only sortie N of the plan (1-based); default: all of them, the battery "
                             "swapped at home between them", flag="sortie", metavar="N")
    lens: str = opt("none", "the lens of the photographs: none (the renderer's exact pinhole, the plan's camera: an "
                    "idealisation) or p4rtk_2018 (one Phantom 4 RTK unit's published calibration: distortion, focal "
                    "length and principal point that SfM is not told; sim.lens)", flag="lens",
                    choices=("none", "p4rtk_2018"))
    write_depth: bool = opt(False, "also save GT depth per photograph (debugging only)", flag="debug-depth")
    poses_only: bool = opt(False, "record each photograph's pose without rendering it (flight, energy and pose "
                           "studies: nothing to reconstruct; the gusts then differ from a rendered flight of the same seed, whose "
                           "image effects draw from the same stream)", flag="poses-only")

    def __post_init__(self):
        if not 1e-3 <= self.timestep_s <= 0.02:
            raise InputError(f"flight.timestep_s must be in [0.001, 0.02] s (the controller's loops need 50 Hz or more), "
                             f"got {self.timestep_s}")

    def effective_realism(self) -> Realism:
        return Realism.clean() if self.clean else self.realism
