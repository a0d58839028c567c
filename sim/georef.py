"""Where the aircraft says each photo was taken: the position the reconstruction gets as a prior, with the errors
a survey's RTK positioning has (Realism: the 1-sigma values and their sources are given there).

- a per-sortie bias: every battery swap is a new power cycle and a new RTK fix, whose error (the network's or
  base station's, the fix's) is held for the sortie;
- a drift: a random walk within the sortie;
- white noise per photo;
- the trigger delay: the position is stamped when the camera is triggered, the exposure comes later, so a
  vehicle still moving at the shutter is reported where it was (velocity x delay).
- the lever arm: by default the reported position is the camera's (the Phantom 4 RTK stamps its CMOS centre,
  as survey software does with an aircraft's published antenna offsets); `lever_arm_m` is an offset that is
  not corrected: the antenna's position is reported, the camera's minus the offset turned by the attitude.
"""

from __future__ import annotations

import numpy as np


class RtkError:
    def __init__(self, realism, rng: np.random.Generator):
        self.r, self.rng = realism, rng
        self.bias = np.zeros(3)
        self.drift = np.zeros(3)
        self.t_last = None

    def new_fix(self) -> None:
        """A new sortie: a new RTK fix, its own bias, the drift restarted."""
        self.bias = self.rng.standard_normal(3) * np.asarray(self.r.rtk_bias_sigma_m) + np.asarray(self.r.rtk_bias_m)
        self.drift = np.zeros(3)
        self.t_last = None

    def reported(self, centre: np.ndarray, velocity: np.ndarray, t_s: float, world_from_body=None) -> np.ndarray:
        """The position reported for a photo whose camera centre is `centre` at time t_s, moving at `velocity`, the
        body turned by world_from_body (3, 3; needed for an uncorrected lever arm)."""
        if self.t_last is not None and self.r.rtk_drift_m_per_sqrt_min > 0:
            dt_min = max(t_s - self.t_last, 0.0) / 60.0
            self.drift = self.drift + self.rng.standard_normal(3) * self.r.rtk_drift_m_per_sqrt_min * np.sqrt(dt_min)
        self.t_last = t_s
        white = self.rng.standard_normal(3) * np.asarray(self.r.rtk_sigma_m)
        arm = np.asarray(getattr(self.r, "lever_arm_m", (0.0, 0.0, 0.0)), float)
        if arm.any():
            centre = centre - (np.eye(3) if world_from_body is None else np.asarray(world_from_body)) @ arm
        return centre - np.asarray(velocity, float) * self.r.trigger_delay_s + self.bias + self.drift + white
