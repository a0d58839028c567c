"""Where the aircraft says each photo was taken: the position the reconstruction gets as a prior, with the errors
a survey's RTK positioning has (Realism: the 1-sigma values and their sources are given there).

- a per-sortie bias: every battery swap is a new power cycle and a new RTK fix, whose error (the network's or
  base station's, the fix's) is held for the sortie;
- a drift: a random walk within the sortie;
- white noise per photo;
- the trigger delay: the position is stamped when the camera is triggered, the exposure comes later, so a
  vehicle still moving at the shutter is reported where it was (velocity x delay).
The lever arm from the antenna to the camera is taken as known and compensated (the reported position is the
camera's), as survey software does with the aircraft's published offsets.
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

    def reported(self, centre: np.ndarray, velocity: np.ndarray, t_s: float) -> np.ndarray:
        """The position reported for a photo whose camera centre is `centre` at time t_s, moving at `velocity`."""
        if self.t_last is not None and self.r.rtk_drift_m_per_sqrt_min > 0:
            dt_min = max(t_s - self.t_last, 0.0) / 60.0
            self.drift = self.drift + self.rng.standard_normal(3) * self.r.rtk_drift_m_per_sqrt_min * np.sqrt(dt_min)
        self.t_last = t_s
        white = self.rng.standard_normal(3) * np.asarray(self.r.rtk_sigma_m)
        return centre - np.asarray(velocity, float) * self.r.trigger_delay_s + self.bias + self.drift + white
