"""The area of a site cut out of a larger model (`sgpg.contract.records.CutArea`): which targets are the
site's, and whether a flight stays where every obstacle is known.

A --bbox import keeps what reaches into the box as targets and everything within its reach as obstacles
(scenes.cityjson); beyond the grown box nothing was imported, so a flight point there, or closer to its
edge than the safety margin, could be inside a building the plan cannot see. The imported polygon is convex
(a rectangle), so a straight line between two points inside it, as a return home flies, stays inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TARGET_PAD_M = 0.5            # a target this close outside the targets' rectangle still counts (rounding)


def in_targets(xy: np.ndarray, targets: np.ndarray, pad: float = TARGET_PAD_M) -> np.ndarray:
    """(n,) bool: points whose xy lie in the targets' rectangle (2, 2) grown by pad."""
    xy = np.asarray(xy, float)[:, :2]
    return ((xy >= targets[0] - pad) & (xy <= targets[1] + pad)).all(axis=1)


@dataclass(frozen=True)
class Containment:
    inside_m: float            # the least distance of a point inside the polygon's edge (negative: outside)
    worst: int                 # index of that point

    def ok(self, margin: float) -> bool:
        return self.inside_m >= margin - 0.05


def containment_each(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(n,) how far inside the polygon (k, 2) each point's xy is: its distance to the nearest edge, negative
    outside."""
    from shapely import contains_xy, distance
    from shapely import points as shp_points
    from shapely.geometry import Polygon

    poly = Polygon(np.asarray(polygon, float))
    xy = np.asarray(points, float)[:, :2]
    d = distance(poly.exterior, shp_points(xy))
    return np.where(contains_xy(poly, xy[:, 0], xy[:, 1]), d, -d)


def containment(points: np.ndarray, polygon: np.ndarray) -> Containment:
    """The point least far inside the polygon, and how far."""
    d = containment_each(points, polygon)
    k = int(np.argmin(d))
    return Containment(float(d[k]), k)
