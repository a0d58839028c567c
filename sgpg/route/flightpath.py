"""The whole planned flight as one polyline: take-off hover point, each leg's intermediate points,
each viewpoint, the return leg and the hover point again.

Built once by the planner from the route and saved beside plan.json (RUN/planning/); the mission
exporters, the report and the recording read it instead of rebuilding it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class FlightPath:
    points: np.ndarray        # (n, 3) float, world ENU
    yaw_deg: np.ndarray       # (n,) heading, clockwise from north (pass-through points keep the previous one)
    pitch_deg: np.ndarray     # (n,) gimbal pitch
    photo: np.ndarray         # (n,) bool, a photographic stop
    viewpoint_id: np.ndarray  # (n,) int, -1 for the hover point and pass-through points

    @staticmethod
    def build(home: np.ndarray, positions: dict, yaw: dict, pitch: dict, route, legs) -> "FlightPath":
        """From viewpoint positions/yaw/pitch keyed by id, the route (ids) and len(route) + 1 legs."""
        pts, ys, ps, photo, vid = [np.asarray(home, float)], [0.0], [0.0], [False], [-1]
        cur_y, cur_p = 0.0, 0.0
        for k, v in enumerate(list(route) + [None]):
            leg = np.asarray(legs[k], float).reshape(-1, 3) if k < len(legs) else np.zeros((0, 3))
            for p in leg:
                pts.append(p), ys.append(cur_y), ps.append(cur_p), photo.append(False), vid.append(-1)
            if v is None:
                pts.append(np.asarray(home, float)), ys.append(cur_y), ps.append(cur_p), photo.append(False)
                vid.append(-1)
            else:
                cur_y, cur_p = float(yaw[v]), float(pitch[v])
                pts.append(np.asarray(positions[v], float)), ys.append(cur_y), ps.append(cur_p), photo.append(True)
                vid.append(int(v))
        return FlightPath(np.array(pts).reshape(-1, 3), np.array(ys), np.array(ps), np.array(photo, bool),
                          np.array(vid, np.int64))

    @staticmethod
    def from_plan(plan) -> "FlightPath":
        """From a `PlanRecord`."""
        vps = plan.by_id
        return FlightPath.build(plan.home, {i: v.position for i, v in vps.items()},
                                {i: v.yaw_deg for i, v in vps.items()}, {i: v.pitch_deg for i, v in vps.items()},
                                plan.route, plan.legs)

    @staticmethod
    def sorties_of(plan) -> list["FlightPath"]:
        """One flight per sortie of a `PlanRecord` (home, transit, viewpoints, transit, home); the
        whole flight as one when the plan records no sorties."""
        vps = plan.by_id
        pos, yaw, pitch = ({i: getattr(v, k) for i, v in vps.items()} for k in ("position", "yaw_deg", "pitch_deg"))
        if not plan.sorties:
            return [FlightPath.from_plan(plan)]
        out = []
        for s in plan.sorties:
            legs = [s.transit_in] + list(plan.legs[s.route_start + 1:s.route_end]) + [s.transit_out]
            out.append(FlightPath.build(plan.home, pos, yaw, pitch, plan.route[s.route_start:s.route_end], legs))
        return out

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def save(self, path: Path) -> None:
        np.savez_compressed(path, points=self.points, yaw_deg=self.yaw_deg, pitch_deg=self.pitch_deg,
                            photo=self.photo, viewpoint_id=self.viewpoint_id)

    @staticmethod
    def load(path: Path) -> "FlightPath":
        with np.load(path) as z:
            return FlightPath(z["points"], z["yaw_deg"], z["pitch_deg"], z["photo"].astype(bool), z["viewpoint_id"])
