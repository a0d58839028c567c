"""Each client's files: the plan's sorties, split again where a client takes fewer waypoints per
mission than a sortie has.

A split is the same cut as the sorties' (sgpg.route.sorties.Cutter), with the client's count as a second
limit: every file starts and ends at the hover point over the take-off spot, with planned transits
(climb, fly over the SDSM, descend), never a straight line from take-off into the middle of the
route. Every file's flight is clearance-checked before it is written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.contract.records import PlanRecord
from sgpg.errors import PlanningError
from sgpg.route.clearance import check_flight
from sgpg.route.flightpath import FlightPath
from sgpg.route.sorties import Cutter, Tour

# Mission items a photo stop adds beyond its waypoint: QGC writes heading (ArduPilot), gimbal, delay, photo, hold.
QGC_ITEMS_PER_PHOTO = 5
QGC_FIXED_ITEMS = 3           # take-off, the speed, land


@dataclass(frozen=True)
class FilePart:
    sortie: int                # 1-based
    part: int                  # 1-based within the sortie
    parts: int                 # how many files the sortie needed for this client
    flight: FlightPath         # hover point, ..., hover point


def client_count(client: str):
    """(points, photos) -> what the client's limit counts: waypoints, or MAVLink items for QGC."""
    if client == "qgc":
        return lambda points, photos: points + QGC_ITEMS_PER_PHOTO * photos + QGC_FIXED_ITEMS
    return lambda points, photos: points


def _sortie_tour(plan: PlanRecord, s, ground_z: float) -> tuple[Tour, list[int]]:
    vps = plan.by_id
    ids = list(plan.route[s.route_start:s.route_end])
    legs = (s.transit_in,) + tuple(plan.legs[s.route_start + 1:s.route_end]) + (s.transit_out,)
    tour = Tour(np.asarray(plan.home, float), ground_z, np.array([vps[i].position for i in ids]).reshape(-1, 3),
                np.array([vps[i].yaw_deg for i in ids]), np.array([vps[i].pitch_deg for i in ids]), legs)
    return tour, ids


def client_parts(plan: PlanRecord, sorties, site, uav, battery, max_altitude_m: float, client: str,
                 limit: int, margin_m: float) -> list[FilePart]:
    """Every file of one client, in flight order, each checked for clearance."""
    count = client_count(client)
    out: list[FilePart] = []
    vps = plan.by_id
    pos, yaw, pitch = ({i: getattr(v, k) for i, v in vps.items()} for k in ("position", "yaw_deg", "pitch_deg"))
    for s, whole in zip(sorties, FlightPath.sorties_of(plan)):
        if count(len(whole), int(whole.photo.sum())) <= limit:
            out.append(FilePart(s.id, 1, 1, whole))
            continue
        tour, ids = _sortie_tour(plan, s, site.ground_z)
        n_legs = np.r_[0, np.cumsum([len(l) for l in tour.legs[1:-1]])]     # points of legs[1..k]

        def counted(a, b, inbound, outbound):
            inner = int(n_legs[b - 1] - n_legs[a])
            return count(2 + len(inbound) + inner + (b - a) + len(outbound), b - a)

        cutter = Cutter(tour, site.sdsm, uav, max_altitude_m)
        pieces = cutter.balanced(battery.budget_j, battery.energy_factor, counted, limit)
        for k, p in enumerate(pieces):
            f = FlightPath.build(plan.home, pos, yaw, pitch, ids[p.start:p.end], p.legs(tour))
            out.append(FilePart(s.id, k + 1, len(pieces), f))
    for fp in out:
        c = check_flight(site.raycaster, fp.flight, [int(i) for i in fp.flight.viewpoint_id[fp.flight.photo]], margin_m)
        if not c.ok:
            raise PlanningError(f"{client} file of sortie {fp.sortie} part {fp.part} breaks the margin: {c.summary()}")
    return out
