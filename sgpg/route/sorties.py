"""Sorties: the route cut into flights that each fit one battery, every one from home and back.

The route (one closed tour) is cut greedily in flight order: a sortie takes viewpoints while its
energy, the take-off climb to the hover point, the transit out to its first viewpoint, the legs
between its viewpoints, the transit back and the landing, stays within the battery's budget
(capacity less the reserve). A transit is a climb-over connection over the SDSM (sgpg.route.solver):
straight up to the lowest safe altitude over the line, across, straight down; the first sortie
starts and the last ends with the route's own legs, so a plan that fits one battery is unchanged.

Energy: Eq. 6 alone is optimistic (ideal induced power, no figure of merit, no avionics, no
acceleration or settling), so a sortie is sized with Eq. 6 times `energy_factor`, the ratio of the
energy the simulator draws flying a plan to Eq. 6 of the same flight, measured on the built-in
scenes (bench/experiments/energy.py; the default is the largest ratio measured, rounded up).

The same cut, with a waypoint limit as well, splits a sortie into several files for a client that
takes fewer waypoints per mission than the sortie has (sgpg.mission).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Callable

import numpy as np

from sgpg.errors import InputError, PlanningError
from sgpg.options import opt
from sgpg.route.energy import UAVParams, angle_diff_deg, moving_energy, turn_time
from sgpg.route.solver import climb_over_points
from sgpg.route.stops import first_stop_seconds
from sgpg.site.sdsm import SDSM

log = logging.getLogger(__name__)

TB60_PAIR_WH = 2 * 274.0        # DJI TB60: 274 Wh each, the M300 RTK flies on two
# measured simulator / model energy per sortie (bench/results/energy.json): 2.21 to 3.11 over the 32 sorties
# of mini and town at 5 cm with 548 and 60 Wh, flown with sgpg-share's plans (sgpg's drew 2.02 to 2.74: the
# default planner turns more per metre); the default is the largest plus 5%, rounded up
ENERGY_FACTOR = 3.3


@dataclass(frozen=True)
class BatteryConfig:
    capacity_wh: float = opt(TB60_PAIR_WH, "battery energy per sortie, Wh (default: the M300 RTK's two TB60)",
                             flag="battery-wh", metavar="WH")
    reserve: float = opt(0.25, "share of the battery still left at landing", flag="battery-reserve")
    energy_factor: float = opt(ENERGY_FACTOR, "energy the simulator measures over Eq. 6 (calibration used to size "
                               "sorties)", flag="energy-factor")

    def __post_init__(self):
        if not self.capacity_wh > 0:
            raise InputError(f"battery capacity must be positive, got {self.capacity_wh} Wh")
        if not 0.0 <= self.reserve < 1.0:
            raise InputError(f"battery reserve must be in [0, 1), got {self.reserve}")
        if not self.energy_factor >= 1.0:
            raise InputError(f"energy factor must be at least 1 (Eq. 6 is a lower bound), got {self.energy_factor}")

    @property
    def budget_j(self) -> float:
        """Energy a sortie may draw, J (the capacity less the reserve)."""
        return self.capacity_wh * 3600.0 * (1.0 - self.reserve)


@dataclass(frozen=True)
class Tour:
    """The route as the cut sees it: home, viewpoints in flight order and the legs between them."""
    home: np.ndarray                 # (3,) take-off hover point
    ground_z: float                  # the ground under it
    points: np.ndarray               # (m, 3) viewpoints in flight order
    yaw_deg: np.ndarray              # (m,)
    pitch_deg: np.ndarray            # (m,)
    legs: tuple                      # m + 1 arrays (k, 3): legs[0] home -> 0, legs[k] k-1 -> k, legs[m] m-1 -> home

    def __len__(self) -> int:
        return len(self.points)


@dataclass(frozen=True)
class Piece:
    """Viewpoints route[start:end] flown from home and back."""
    start: int
    end: int
    inbound: np.ndarray              # (k, 3) intermediate points home -> route[start]
    outbound: np.ndarray             # (k, 3) intermediate points route[end - 1] -> home
    energy_eq6_j: float

    def legs(self, tour: Tour) -> list[np.ndarray]:
        """The piece's own legs, len(end - start) + 1, for FlightPath.build."""
        return [self.inbound] + [np.asarray(tour.legs[k]) for k in range(self.start + 1, self.end)] + [self.outbound]


def _chain(*parts) -> np.ndarray:
    return np.vstack([np.asarray(p, float).reshape(-1, 3) for p in parts])


class Cutter:
    """Greedy cut of a tour by an energy budget and, optionally, a waypoint count.

    Energies are Eq. 6's powers over the flight's own speeds (sgpg.route.energy.moving_energy: cruise,
    or the vertical speed on climbs) plus hovering for every turn and shot; a piece's energy runs
    from the ground under the hover point, up, out, along its viewpoints, back and down."""

    def __init__(self, tour: Tour, sdsm: SDSM | None, uav: UAVParams, max_altitude_m: float):
        self.tour, self.sdsm, self.uav, self.max_alt = tour, sdsm, uav, max_altitude_m
        m = len(tour)
        step = np.zeros(m)
        for k in range(1, m):
            turn = turn_time(angle_diff_deg(tour.yaw_deg[k], tour.yaw_deg[k - 1]),
                             abs(tour.pitch_deg[k] - tour.pitch_deg[k - 1]), uav)
            step[k] = moving_energy(_chain(tour.points[k - 1], tour.legs[k], tour.points[k]), uav)[0] + uav.p_lift_w * turn
        self.prefix = np.cumsum(step)                  # prefix[k]: energy from viewpoint 0 to k (settle at k)
        self.ground = np.array([tour.home[0], tour.home[1], min(tour.ground_z, tour.home[2])])
        self._in: dict[int, np.ndarray] = {}
        self._out: dict[int, np.ndarray] = {}
        self._e_in: dict[int, float] = {}
        self._e_out: dict[int, float] = {}

    def transit(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self.sdsm is None:
            return np.zeros((0, 3))
        mid = climb_over_points(self.sdsm, a, b, self.max_alt)
        if mid is None:
            raise PlanningError(f"no transit between {np.round(a, 1).tolist()} and {np.round(b, 1).tolist()} stays "
                                f"below the {self.max_alt:g} m altitude limit")
        keep = np.linalg.norm(mid - a, axis=1) > 1e-6
        keep &= np.linalg.norm(mid - b, axis=1) > 1e-6
        return mid[keep]

    def inbound(self, k: int) -> np.ndarray:
        if k not in self._in:
            t = self.tour
            self._in[k] = np.asarray(t.legs[0]) if k == 0 else self.transit(t.home, t.points[k])
        return self._in[k]

    def outbound(self, k: int) -> np.ndarray:
        if k not in self._out:
            t = self.tour
            self._out[k] = np.asarray(t.legs[len(t)]) if k == len(t) - 1 else self.transit(t.points[k], t.home)
        return self._out[k]

    def energy_in(self, a: int) -> float:
        if a not in self._e_in:
            t, u = self.tour, self.uav
            pts = _chain(self.ground, t.home, self.inbound(a), t.points[a])
            self._e_in[a] = moving_energy(pts, u)[0] + u.p_lift_w * first_stop_seconds(t.pitch_deg[a], u)
        return self._e_in[a]

    def energy_out(self, k: int) -> float:
        if k not in self._e_out:
            t = self.tour
            self._e_out[k] = moving_energy(_chain(t.points[k], self.outbound(k), t.home, self.ground), self.uav)[0]
        return self._e_out[k]

    def energy(self, a: int, b: int) -> float:
        """Energy of a piece over route[a:b], take-off and landing included (J, before the factor)."""
        return float(self.energy_in(a) + self.prefix[b - 1] - self.prefix[a] + self.energy_out(b - 1))

    def cut(self, budget_j: float, factor: float = 1.0, count: Callable | None = None,
            limit: int | None = None) -> list[Piece]:
        """Pieces covering the tour in order, each within the budget (energy x factor) and the
        count limit (count(a, b, inbound, outbound) of route[a:b])."""
        m, pieces, a = len(self.tour), [], 0
        budget = budget_j / factor
        while a < m:
            best = None
            for b in range(a + 1, m + 1):
                if self.energy_in(a) + self.prefix[b - 1] - self.prefix[a] > budget:
                    break
                if limit is not None and count(a, b, self.inbound(a), np.zeros((0, 3))) > limit:
                    break
                fits = self.energy(a, b) <= budget
                if fits and (limit is None or count(a, b, self.inbound(a), self.outbound(b - 1)) <= limit):
                    best = b
            if best is None:
                raise self._too_small(a, budget_j, factor, count, limit)
            pieces.append(Piece(a, best, self.inbound(a), self.outbound(best - 1), self.energy(a, best)))
            a = best
        return pieces

    def balanced(self, budget_j: float, factor: float = 1.0, count: Callable | None = None,
                 limit: int | None = None, steps: int = 12) -> list[Piece]:
        """As few pieces as `cut` makes, but evened out: the budget and the limit are lowered together
        (bisection) as far as the same number of pieces still covers the tour, so that no piece is a
        small remainder and every battery keeps more than its reserve."""
        pieces = self.cut(budget_j, factor, count, limit)
        if len(pieces) < 2:
            return pieces
        lo, hi = 1.0 / len(pieces), 1.0
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            try:
                trial = self.cut(budget_j * mid, factor, count, None if limit is None else max(2, int(limit * mid)))
            except InputError:
                trial = None
            if trial is not None and len(trial) == len(pieces):
                hi, pieces = mid, trial
            else:
                lo = mid
        return pieces

    def _too_small(self, a: int, budget_j: float, factor: float, count, limit) -> InputError:
        if limit is not None and count(a, a + 1, self.inbound(a), self.outbound(a)) > limit:
            return InputError(f"a waypoint limit of {limit} cannot hold even one viewpoint with its transits from and "
                              f"to home (needs {count(a, a + 1, self.inbound(a), self.outbound(a))})")
        need = self.energy(a, a + 1) * factor
        return InputError(f"the battery is too small: flying to viewpoint {a} of the route and back takes "
                          f"{need / 3600:.1f} Wh (calibrated energy model), more than the {budget_j / 3600:.1f} Wh "
                          f"the battery gives above its reserve; raise --battery-wh")


def _check_longest_stop(tour: Tour, uav: UAVParams, battery: BatteryConfig) -> None:
    """InputError when the battery cannot hover through the route's longest photo stop (sgpg.route.stops)."""
    if not len(tour):
        return
    dy = angle_diff_deg(tour.yaw_deg[1:], tour.yaw_deg[:-1])
    dp = np.abs(np.diff(tour.pitch_deg))
    longest = float(np.max(np.r_[first_stop_seconds(tour.pitch_deg, uav), turn_time(dy, dp, uav)]))
    need = uav.p_lift_w * longest * battery.energy_factor
    if need > battery.budget_j:
        raise InputError(f"the battery is too small for the longest photo stop: {longest:.0f} s of hovering takes "
                         f"{need / 3600:.2f} Wh (calibrated), more than the {battery.budget_j / 3600:.2f} Wh it gives "
                         f"above its reserve; raise --battery-wh or shorten --settle")


def cut_sorties(tour: Tour, sdsm: SDSM | None, uav: UAVParams, battery: BatteryConfig,
                max_altitude_m: float) -> list[Piece]:
    """The route cut into battery-sized sorties."""
    _check_longest_stop(tour, uav, battery)
    cutter = Cutter(tour, sdsm, uav, max_altitude_m)
    pieces = cutter.balanced(battery.budget_j, battery.energy_factor)
    if len(pieces) > 1:
        log.info("%d sorties of %s viewpoints (battery %.0f Wh, %.0f%% reserve)", len(pieces),
                 "/".join(str(p.end - p.start) for p in pieces), battery.capacity_wh, 100 * battery.reserve)
    return pieces


def joined_legs(tour: Tour, pieces: list[Piece]) -> list[np.ndarray]:
    """The route's legs with each inner sortie boundary flown through home: legs[b] = outbound of the
    sortie ending at b, the hover point, inbound of the next."""
    legs = [np.asarray(l, float).reshape(-1, 3) for l in tour.legs]
    for prev, nxt in zip(pieces, pieces[1:]):
        legs[nxt.start] = np.vstack([prev.outbound, tour.home[None, :], nxt.inbound])
    return legs
