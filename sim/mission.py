"""The mission script: a plan turned into the list of setpoints and events the simulated vehicle
executes, in order. No physics here; `sim.flight` runs the script on `sim.physics`.

Per sortie (sgpg.route.sorties; a plan without sorties is one): take off vertically from the ground
under the take-off point to the hover point, then fly the sortie's polyline: pass through its
transit and detour points; at a viewpoint, fly to where the body's camera centre will be on it
after the turn, then the photo stop of sgpg.route.stops as every mission file commands it: turn to
the heading at the plan's yaw rate, tilt the gimbal and wait its time plus the settle wait (the
settle rule is watched, not waited for), shoot, hold. Fly back to the hover point, descend and land.
Between sorties the battery is swapped on the ground.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable

import numpy as np

from sgpg.contract.records import PlanRecord, ViewpointRecord
from sgpg.errors import InputError
from sgpg.route.energy import UAVParams
from sgpg.route.flightpath import FlightPath
from sgpg.route.stops import Stop, flight_stops

TAKEOFF_HOLD_S = 0.5          # on the ground before the climb
LANDED_HOLD_S = 1.0           # on the ground after landing
GROUND_CLEARANCE_M = 0.3      # the body's centre of mass above the ground when standing


@dataclass(frozen=True)
class Event:
    kind: str                           # hold | fly | turn | gimbal | settle | shoot | phase | battery
    point: np.ndarray | None = None     # fly: the segment's end (body centre of mass, world ENU)
    value: float = 0.0                  # hold, settle: seconds; turn: heading (rad, ENU, ccw from east); gimbal: pitch (rad);
                                        # battery: the sortie number flown on the fresh battery
    viewpoint: ViewpointRecord | None = None   # shoot
    label: str = ""                     # phase: takeoff | mission | landing
    stop: Stop | None = None            # settle: the photo stop's parts


def heading_enu(yaw_deg: float) -> float:
    """Body heading (rad, counter-clockwise from east) of a compass heading (deg clockwise from north)."""
    return float(np.radians(90.0 - yaw_deg))


def stop_events(vp: ViewpointRecord, st: Stop, at: np.ndarray) -> list[Event]:
    """A photo stop at body position `at`: the events of sgpg.route.stops."""
    return [Event("fly", at), Event("turn", value=heading_enu(vp.yaw_deg)),
            Event("gimbal", value=float(np.radians(vp.pitch_deg))),
            Event("settle", value=st.gimbal_s + st.settle_s, viewpoint=vp, stop=st), Event("shoot", viewpoint=vp),
            Event("hold", value=st.shoot_s)]


def _flight_events(flight: FlightPath, vps: dict, ground: np.ndarray, camera_offset, uav: UAVParams) -> list[Event]:
    """Take off, fly one sortie's polyline (shooting at its photo stops), return and land."""
    home = flight.points[0]
    ev = [Event("phase", label="takeoff"), Event("hold", value=TAKEOFF_HOLD_S), Event("fly", home),
          Event("phase", label="mission")]
    stops = flight_stops(flight.yaw_deg, flight.pitch_deg, flight.photo, uav)
    for p, st, vid in list(zip(flight.points, stops, flight.viewpoint_id))[1:-1]:
        if st is None:
            ev.append(Event("fly", np.asarray(p, float)))
            continue
        vp = vps[int(vid)]
        ev += stop_events(vp, st, np.asarray(vp.position, float) - camera_offset(heading_enu(vp.yaw_deg)))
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
    uav = plan_vehicle(plan)
    ev: list[Event] = []
    for k in chosen:
        ev.append(Event("battery", value=float(k + 1)))
        ev += _flight_events(flights[k], vps, ground, camera_offset, uav)
    return ev


def plan_vehicle(plan: PlanRecord) -> UAVParams:
    """The vehicle the plan was sized for (plan.json config.uav; fields it does not record take their
    defaults, so a plan written before the stop model flies today's stop)."""
    known = {f.name for f in fields(UAVParams)}
    return UAVParams(**{k: v for k, v in (plan.config.get("uav") or {}).items() if k in known})


def start_position(plan: PlanRecord, ground_z: float) -> np.ndarray:
    home = np.asarray(plan.home, float)
    return np.array([home[0], home[1], ground_z + GROUND_CLEARANCE_M])
