"""The photo stop: how long a stop at a viewpoint takes, one model for the sortie sizing, every
mission file and the simulator.

Once the vehicle has stopped at the waypoint it turns to the view's heading (the shorter way, at
`yaw_rate_dps`), then tilts the gimbal (at `gimbal_rate_dps`), then waits `settle_s` for the airframe
and the gimbal to settle, then shoots and holds for `shoot_s` (trigger, exposure, write). The steps run
one after another because that is how the clients run them: DJI WPML action groups and Litchi actions
are sequential, ArduPilot's CONDITION_YAW holds back the gimbal command until the turn is done, PX4
completes a waypoint only once its heading is reached. So the time a client takes for a stop is this
model's (at most, where a client turns faster than `yaw_rate_dps`), and the waits the files write are
the model's parts (sgpg.mission.waypoints.Waypoint.stop).

The heading the vehicle arrives with at the first stop of a sortie is the client's (take-off heading,
yaw mode), so that stop is sized and written for a half turn and a gimbal tilt from level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FIRST_TURN_DEG = 180.0        # the turn sized for a sortie's first stop (the arrival heading is unknown)


@dataclass(frozen=True)
class Stop:
    """One photo stop's parts, s."""

    turn_s: float
    gimbal_s: float
    settle_s: float
    shoot_s: float

    @property
    def to_shot_s(self) -> float:
        """From arrival at the waypoint to the shutter."""
        return self.turn_s + self.gimbal_s + self.settle_s

    @property
    def total_s(self) -> float:
        return self.to_shot_s + self.shoot_s


def stop_seconds(dyaw_deg, dpitch_deg, uav):
    """Duration (s) of photo stops turning by dyaw and tilting by dpitch (floats or arrays; degrees,
    signs ignored); `uav` is a sgpg.route.energy.UAVParams."""
    return abs(dyaw_deg) / uav.yaw_rate_dps + abs(dpitch_deg) / uav.gimbal_rate_dps + uav.settle_s + uav.shoot_s


def first_stop_seconds(pitch_deg, uav):
    """Duration (s) of a sortie's first photo stop at gimbal pitch `pitch_deg` (see FIRST_TURN_DEG)."""
    return stop_seconds(FIRST_TURN_DEG, pitch_deg, uav)


def stop(dyaw_deg: float, dpitch_deg: float, uav) -> Stop:
    """One stop's parts."""
    return Stop(abs(dyaw_deg) / uav.yaw_rate_dps, abs(dpitch_deg) / uav.gimbal_rate_dps, uav.settle_s, uav.shoot_s)


def angle_diff_deg(a, b):
    """Smallest absolute difference of angles in degrees (wrapping at 360)."""
    d = np.abs(np.asarray(a, float) - np.asarray(b, float)) % 360.0
    return np.minimum(d, 360.0 - d)


def flight_stops(yaw_deg, pitch_deg, photo, uav) -> list[Stop | None]:
    """Each point's photo stop along a flight (None at pass-through points): the turn from the previous
    stop's heading and the tilt from its pitch; the first stop turns by FIRST_TURN_DEG from a level gimbal."""
    out: list[Stop | None] = []
    last = None
    for yaw, pitch, shot in zip(yaw_deg, pitch_deg, photo):
        if not shot:
            out.append(None)
            continue
        dyaw, dpitch = (FIRST_TURN_DEG, pitch) if last is None else (float(angle_diff_deg(yaw, last[0])), pitch - last[1])
        out.append(stop(dyaw, dpitch, uav))
        last = (yaw, pitch)
    return out
