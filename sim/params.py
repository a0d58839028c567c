"""Physical parameters of the simulated vehicle and its sensors (SI units), with their sources.

M300 RTK class quadrotor:
- mass 6.3 kg with two TB60 batteries (DJI specifications) + 0.8 kg gimbal camera (Zenmuse P1
  with lens) = 7.1 kg, as in the planner's energy model;
- arm length 0.4475 m: half the 895 mm diagonal wheelbase (specifications);
- rotor disc: 21-inch (0.533 m) propellers (specifications);
- inertia (in the URDF) Ixx = Iyy = 0.27, Izz = 0.50 kg m^2 for the 6.3 kg body, plus a 0.8 kg
  gimbal: four 0.55 kg motor+propeller+arm masses at the arm tips and a central box (our estimate);
- thrust constant kf = 1.8e-4 N/(rad/s)^2: hover at 3 x 10^2 rad/s (about 2,900 rpm), typical for
  21-inch propellers (assumption); drag-torque constant km = 0.016 kf m (a common ratio for
  propellers of this size, assumption); rotor speed 0..480 rad/s (thrust/weight 2.4, assumption);
- linear aerodynamic drag: quadratic, C_D A = 0.20 m^2 (as the planner's C_D = 1.0, A = 0.20 m^2);
- ground effect (optional): Cheeseman-Bennett T / (1 - (R / 4z)^2) for z > R/2.
Energy: electrical power = sum of rotor induced powers T^1.5 / sqrt(2 rho A_disc) / FM + avionics,
with figure of merit FM = 0.65 (typical for small multirotor propellers) and 70 W of avionics,
payload and gimbal (assumption).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.constants import AIR_DENSITY, GRAVITY
from sgpg.options import opt
from sgpg.parsing import parse_vector3
from sgpg.route.energy import M300


@dataclass(frozen=True)
class VehicleParams:
    mass_kg: float = opt(M300.mass_kg, "mass, kg (the planner's Eq. 6 vehicle, one source)")
    arm_m: float = opt(0.4475, "arm length, m (half the 895 mm wheelbase)")
    rotor_radius_m: float = opt(float(np.sqrt(M300.rotor_area_m2 / 4 / np.pi)), "rotor radius, m")
    kf: float = opt(1.8e-4, "thrust constant, N/(rad/s)^2")
    km_over_kf_m: float = opt(0.016, "drag-torque constant over thrust constant, m")
    w_min: float = opt(0.0, "lowest rotor speed, rad/s")
    w_max: float = opt(480.0, "highest rotor speed, rad/s")
    drag_cda_m2: float = opt(M300.drag_coefficient * M300.frontal_area_m2, "drag coefficient x area, m^2")
    ground_effect: bool = opt(False, "model ground effect (Cheeseman-Bennett)")
    figure_of_merit: float = opt(0.65, "rotor figure of merit")
    avionics_w: float = opt(70.0, "avionics, payload and gimbal power, W")
    gimbal_rate_dps: float = opt(M300.gimbal_rate_dps, "gimbal pitch rate, deg/s")
    pitch_min_deg: float = opt(-90.0, "lowest gimbal pitch, deg")
    pitch_max_deg: float = opt(30.0, "highest gimbal pitch, deg")
    air_density: float = opt(AIR_DENSITY, "air density, kg/m^3")

    @property
    def weight_n(self) -> float:
        return self.mass_kg * GRAVITY

    @property
    def disc_area_m2(self) -> float:
        return float(np.pi * self.rotor_radius_m ** 2)

    @property
    def km(self) -> float:
        return self.kf * self.km_over_kf_m

    @property
    def hover_w(self) -> float:
        return float(np.sqrt(self.weight_n / 4 / self.kf))

    def electrical_power(self, thrusts: np.ndarray) -> float:
        """Electrical power (W) for rotor thrusts (4,) N, by momentum theory."""
        t = np.maximum(np.asarray(thrusts, float), 0.0)
        induced = (t ** 1.5).sum() / np.sqrt(2 * self.air_density * self.disc_area_m2)
        return float(induced / self.figure_of_merit + self.avionics_w)

    def hover_power(self) -> float:
        return self.electrical_power(np.full(4, self.weight_n / 4))


@dataclass(frozen=True)
class Realism:
    """Faults and realism, on by default so that a clean simulation does not flatter the plan."""
    wind_ms: tuple[float, float, float] = opt((2.0, 1.0, 0.0), "steady wind, m/s east, north, up", flag="wind",
                                              parse=parse_vector3, metavar="E,N,U")
    gust_sigma_ms: float = opt(1.0, "gust strength, m/s 1-sigma (Ornstein-Uhlenbeck)", flag="gusts", metavar="MS")
    gust_tau_s: float = opt(3.0, "gust correlation time, s")
    rtk_sigma_m: tuple[float, float, float] = opt((0.01, 0.01, 0.015), "1-sigma noise per photo on the positions "
                                                  "given to reconstruction, m (a DJI RTK module's stated accuracy: "
                                                  "1 cm + 1 ppm horizontal, 1.5 cm + 1 ppm vertical)",
                                                  flag="rtk-noise", parse=parse_vector3, metavar="SX,SY,SZ")
    rtk_bias_sigma_m: tuple[float, float, float] = opt((0.015, 0.015, 0.03), "1-sigma of each sortie's RTK bias, m "
                                                       "(a network RTK fix's error held over a sortie; an assumption "
                                                       "of a few centimetres, larger in height; a base station on an "
                                                       "unsurveyed point errs by metres)", flag="rtk-bias",
                                                       parse=parse_vector3, metavar="SX,SY,SZ")
    rtk_bias_m: tuple[float, float, float] = opt((0.0, 0.0, 0.0), "a fixed bias added to every sortie's, m (east, "
                                                 "north, up; for studies of a known error)", parse=parse_vector3,
                                                 metavar="E,N,U")
    rtk_drift_m_per_sqrt_min: float = opt(0.003, "RTK drift within a sortie, m per sqrt(minute) (random walk; assumption)")
    trigger_delay_s: float = opt(0.05, "from the camera trigger (when the position is stamped) to the exposure, s "
                                 "(assumption for a mechanical shutter)")
    lever_arm_m: tuple[float, float, float] = opt((0.0, 0.0, 0.0), "the camera's offset from the RTK antenna that the "
                                                  "reported positions are NOT corrected for, body frame (forward, left, "
                                                  "up), m; 0: corrected, as the Phantom 4 RTK reports its camera's "
                                                  "(CMOS) position. A camera under a top antenna that is not "
                                                  "corrected: about 0,0,-0.2 (assumption)", flag="lever-arm",
                                                  parse=parse_vector3, metavar="F,L,U")
    image_noise_sigma: float = opt(2.0, "sensor noise, DN (0..255)")
    exposure_jitter: float = opt(0.06, "relative exposure gain jitter (1 sigma)")
    vignetting: float = opt(0.25, "corner darkening fraction")
    light_gradient: float = opt(0.15, "amplitude of a per-image illumination gradient")

    @staticmethod
    def clean() -> "Realism":
        zero = (0.0, 0.0, 0.0)
        return Realism(wind_ms=zero, gust_sigma_ms=0.0, gust_tau_s=0.0, rtk_sigma_m=zero, rtk_bias_sigma_m=zero,
                       rtk_bias_m=zero, rtk_drift_m_per_sqrt_min=0.0, trigger_delay_s=0.0, image_noise_sigma=0.0, exposure_jitter=0.0,
                       vignetting=0.0, light_gradient=0.0)
