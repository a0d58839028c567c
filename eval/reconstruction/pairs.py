"""Which images SfM matches: the nearest camera centres, and the images whose footprints overlap.

Spatial pairing alone (the `max_neighbours` nearest centres within `max_pair_distance_m`) misses the
partners of a low view between buildings: its nearest centres look elsewhere, and the views that see
what it sees are farther away. The plan knows what each image looks at: its viewpoint's target. Two
images are footprint partners when the discs they cover around their targets overlap (each disc's
radius is the half-width of the image at the target's distance) and their optical axes are within
`max_axis_angle_deg`; each image takes its `max_neighbours` closest partners (by target distance over
the radii's sum). Only what a real flight has is used: the reported positions (RTK), the gimbal's yaw
and pitch, and the plan's targets. SfMConfig.pairing takes their union (`plan`, the default), or one
kind alone. Most of the spatial pairs the footprints do not give are wasted (on zhlp at 2 cm 24% of
2,361 verified; on town's sgpg plan dropping them kept 377/378 registered), but not all: on mini's
sparse sgpg-share plan the footprint pairs alone registered 35 of 48 images against 42.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from sgpg.geometry.orientation import direction


def spatial_pairs(centres: np.ndarray, k: int, max_distance: float) -> set[tuple[int, int]]:
    """Each image with its k nearest centres within max_distance."""
    n = len(centres)
    if n < 2:
        return set()
    dist, idx = cKDTree(centres).query(centres, k=min(n, k + 1), distance_upper_bound=max_distance)
    return {(min(i, int(j)), max(i, int(j))) for i in range(n) for d, j in zip(dist[i], idx[i])
            if j < n and j != i and np.isfinite(d)}


def footprint_pairs(centres: np.ndarray, yaw_deg: np.ndarray, pitch_deg: np.ndarray, targets: np.ndarray,
                    half_fov_rad: float, k: int, max_axis_angle_deg: float) -> set[tuple[int, int]]:
    """Each image with its k best footprint partners (module text)."""
    n = len(centres)
    if n < 2:
        return set()
    axes = direction(np.radians(yaw_deg), np.radians(pitch_deg))
    radius = np.linalg.norm(targets - centres, axis=1) * np.tan(half_fov_rad)
    near = cKDTree(targets).query_ball_point(targets, radius + radius.max())     # no n x n matrix
    cos_max = np.cos(np.radians(max_axis_angle_deg))
    out = set()
    for i in range(n):
        js = np.array([j for j in near[i] if j != i], dtype=np.int64)
        if len(js) == 0:
            continue
        gap = np.linalg.norm(targets[js] - targets[i], axis=1) / np.maximum(radius[i] + radius[js], 1e-12)
        ok = (gap < 1.0) & (axes[js] @ axes[i] >= cos_max)
        js, gap = js[ok], gap[ok]
        for j in js[np.lexsort((js, gap))][:k]:
            out.add((min(i, int(j)), max(i, int(j))))
    return out


def write_pairs(path, names: list[str], pairs: set[tuple[int, int]]) -> None:
    """COLMAP's match list: one `name1 name2` per line, in a stable order."""
    with open(path, "w") as f:
        for i, j in sorted(pairs):
            f.write(f"{names[i]} {names[j]}\n")
