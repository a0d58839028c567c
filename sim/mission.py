"""The mission script: a plan turned into the list of setpoints and events the simulated vehicle
executes, in order. No physics here; `sim.flight` runs the script on `sim.physics`.

Per sortie (sgpg.route.sorties; a plan without sorties is one): take off vertically from the ground
under the take-off point to the hover point, then fly the sortie's polyline: pass through its
transit and detour points; at a viewpoint, fly to where the body's camera centre will be on it
after the turn, turn to the heading, tilt the gimbal, settle and shoot; fly back to the hover
point, descend and land. Between sorties the battery is swapped on the ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from sgpg.contract.records import PlanRecord, ViewpointRecord
from sgpg.errors import InputError
from sgpg.route.flightpath import FlightPath

TAKEOFF_HOLD_S = 0.5          # on the ground before the climb
LANDED_HOLD_S = 1.0           # on the ground after landing
GROUND_CLEARANCE_M = 0.3      # the body's centre of mass above the ground when standing


@dataclass(frozen=True)
class Event:
    kind: str                           # hold | fly | turn | gimbal | shoot | phase | battery
    point: np.ndarray | None = None     # fly: the segment's end (body centre of mass, world ENU)
    value: float = 0.0                  # hold: seconds; turn: heading (rad, ENU, ccw from east); gimbal: pitch (rad);
                                        # battery: the sortie number flown on the fresh battery
    viewpoint: ViewpointRecord | None = None   # shoot
    label: str = ""                     # phase: takeoff | mission | landing


def heading_enu(yaw_deg: float) -> float:
    """Body heading (rad, counter-clockwise from east) of a compass heading (deg clockwise from north)."""
    return float(np.radians(90.0 - yaw_deg))


def _flight_events(flight: FlightPath, vps: dict, ground: np.ndarray, camera_offset) -> list[Event]:
    """Take off, fly one sortie's polyline (shooting at its photo stops), return and land."""
    home = flight.points[0]
    ev = [Event("phase", label="takeoff"), Event("hold", value=TAKEOFF_HOLD_S), Event("fly", home),
          Event("phase", label="mission")]
    for p, photo, vid in zip(flight.points[1:-1], flight.photo[1:-1], flight.viewpoint_id[1:-1]):
        if not photo:
            ev.append(Event("fly", np.asarray(p, float)))
            continue
        vp = vps[int(vid)]
        h = heading_enu(vp.yaw_deg)
        ev += [Event("fly", np.asarray(vp.position, float) - camera_offset(h)), Event("turn", value=h),
               Event("gimbal", value=float(np.radians(vp.pitch_deg))), Event("shoot", viewpoint=vp)]
    ev += [Event("fly", home), Event("phase", label="landing"), Event("fly", ground), Event("hold", value=LANDED_HOLD_S)]
    return ev


def mission_script(plan: PlanRecord, ground_z: float, camera_offset: Callable[[float], np.ndarray],
                   sortie: int | None = None) -> list[Event]:
    """The events of the flight: every sortie in turn, each from the ground and back to it, with a
    battery swap between them ("battery" events), or only sortie number `sortie` (1-based).
    camera_offset(heading) is the (3,) world offset from the body's centre of mass to the camera
    centre at that heading."""
    flights = FlightPath.sorties_of(plan)
    if sortie is not None and not 1 <= sortie <= len(flights):
        raise InputError(f"the plan has {len(flights)} sorties; there is no sortie {sortie}")
    chosen = range(len(flights)) if sortie is None else [sortie - 1]
    ground = start_position(plan, ground_z)
    vps = plan.by_id
    ev: list[Event] = []
    for k in chosen:
        ev.append(Event("battery", value=float(k + 1)))
        ev += _flight_events(flights[k], vps, ground, camera_offset)
    return ev


def start_position(plan: PlanRecord, ground_z: float) -> np.ndarray:
    home = np.asarray(plan.home, float)
    return np.array([home[0], home[1], ground_z + GROUND_CLEARANCE_M])
