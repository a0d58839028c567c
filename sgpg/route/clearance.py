"""The plan's safety check: how close the planned flight comes to the proxy, measured in 3D.

Every viewpoint and the home hover point must be at least `margin` from the proxy mesh, and every
leg of the flight polyline, sampled every `step` metres (0.5 by default, both ends included), too;
the vertical take-off and landing under the hover point are the only part allowed to touch the
ground. Every viewpoint must be on the route (reachable). A plan that fails is never written
(sgpg.plan.planner); `sgpg check --run RUN` runs the same check on a plan on disk.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sgpg.geometry.raycast import Raycaster
from sgpg.route.flightpath import FlightPath

STEP_M = 0.5


@dataclass
class Clearance:
    margin_m: float
    min_viewpoint_m: float
    min_leg_m: float
    close_viewpoints: list[int] = field(default_factory=list)     # ids closer than the margin
    close_legs: list[int] = field(default_factory=list)           # polyline segment indices closer than the margin
    unreachable: list[int] = field(default_factory=list)          # viewpoint ids not on the route
    worst_leg_point: list[float] | None = None

    @property
    def ok(self) -> bool:
        return not (self.close_viewpoints or self.close_legs or self.unreachable)

    def summary(self) -> str:
        state = "ok" if self.ok else "VIOLATED"
        text = (f"clearance {state}: margin {self.margin_m:.2f} m, closest viewpoint {self.min_viewpoint_m:.2f} m, "
                f"closest leg sample {self.min_leg_m:.2f} m")
        if self.close_viewpoints:
            text += f"; viewpoints within the margin: {self.close_viewpoints[:20]}"
        if self.close_legs:
            text += f"; {len(self.close_legs)} leg segments within the margin (worst near {self.worst_leg_point})"
        if self.unreachable:
            text += f"; viewpoints not on the route: {self.unreachable[:20]}"
        return text

    def to_dict(self) -> dict:
        return {"ok": self.ok, "margin_m": self.margin_m, "min_viewpoint_m": self.min_viewpoint_m,
                "min_leg_m": self.min_leg_m, "close_viewpoints": self.close_viewpoints,
                "close_legs": len(self.close_legs), "unreachable": self.unreachable}


def leg_samples(a: np.ndarray, b: np.ndarray, step: float = STEP_M) -> tuple[np.ndarray, np.ndarray]:
    """Points every `step` along each segment a->b (n, 3), both ends included, and their segment index."""
    length = np.linalg.norm(b - a, axis=1)
    k = np.maximum(1, np.ceil(length / step)).astype(np.int64)
    seg = np.repeat(np.arange(len(a)), k + 1)
    t = (np.arange(len(seg)) - np.repeat(np.cumsum(k + 1) - (k + 1), k + 1)) / np.repeat(k, k + 1)
    return a[seg] + (b - a)[seg] * t[:, None], seg


def viewpoint_clearance(raycaster: Raycaster, positions: np.ndarray) -> np.ndarray:
    return raycaster.distance(positions) if len(positions) else np.zeros(0)


def check_flight(raycaster: Raycaster, flight: FlightPath, viewpoint_ids: list[int], margin: float,
                 step: float = STEP_M, tolerance: float = 1e-3) -> Clearance:
    """The 3D clearance of a planned flight (home, legs, viewpoints, home) to the proxy."""
    d_vp = viewpoint_clearance(raycaster, flight.points)
    photo = flight.photo
    ids = flight.viewpoint_id
    pts, seg = leg_samples(flight.points[:-1], flight.points[1:], step)
    d_leg = raycaster.distance(pts)
    close = d_leg < margin - tolerance
    route_ids = set(int(i) for i in ids[photo])
    c = Clearance(margin, float(d_vp[photo].min()) if photo.any() else float("inf"),
                  float(d_leg.min()) if len(d_leg) else float("inf"),
                  sorted(int(i) for i in ids[photo & (d_vp < margin - tolerance)]),
                  sorted(set(int(s) for s in seg[close])),
                  sorted(set(viewpoint_ids) - route_ids))
    if close.any():
        c.worst_leg_point = np.round(pts[np.argmin(d_leg)], 2).tolist()
    if d_vp[0] < margin - tolerance:          # the hover point over the take-off spot
        c.close_legs = sorted(set(c.close_legs) | {0})
    return c


def polyline_clearance(raycaster: Raycaster, points: np.ndarray, step: float = STEP_M) -> tuple[float, np.ndarray]:
    """(smallest distance to the mesh, the point where it is) along a polyline (n, 3) sampled every `step`."""
    pts = np.asarray(points, float).reshape(-1, 3)
    if len(pts) < 2:
        d = raycaster.distance(pts) if len(pts) else np.full(1, np.inf)
        return float(d.min()), pts[0] if len(pts) else np.zeros(3)
    samples, _ = leg_samples(pts[:-1], pts[1:], step)
    d = raycaster.distance(samples)
    k = int(np.argmin(d))
    return float(d[k]), samples[k]
