"""The stereo pair rules, one set for the planners and the dense stage.

Two views make a stereo pair on a surface point when the parallax between their rays to the point is
within [min_parallax_deg, max_parallax_deg] (too little: no depth; too much: no match), their optical
axes are within max_axis_angle_deg, and the baseline runs mostly across the reference view (at most
max_forward of it along the reference's optical axis: rectification degenerates for forward motion).

The dense stage (eval.reconstruction.dense) picks its neighbours by these rules with the forward limit
DENSE_MAX_FORWARD; the planners (sgpg-share's partners, sgpg-global's view graph) judge pairs by the
same function with the parallax and axis limits of the same defaults, and a forward limit of their own
(PruneConfig.max_forward, off by default: measured, it costs views without buying F).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_PARALLAX_DEG = 4.0
MAX_PARALLAX_DEG = 35.0
MAX_AXIS_ANGLE_DEG = 40.0
DENSE_MAX_FORWARD = 0.4


@dataclass(frozen=True)
class PairRules:
    min_parallax_deg: float = MIN_PARALLAX_DEG
    max_parallax_deg: float = MAX_PARALLAX_DEG
    max_axis_angle_deg: float = MAX_AXIS_ANGLE_DEG
    max_forward: float = DENSE_MAX_FORWARD


def parallax_deg(point: np.ndarray, ref_centre: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(...) the angle at point between the rays to ref_centre and to centres, deg (arrays (..., 3), world)."""
    ray = ref_centre - point
    ray = ray / np.linalg.norm(ray, axis=-1, keepdims=True)
    other = centres - point
    cos = np.einsum("...j,...j->...", other, ray) / np.linalg.norm(other, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def axes_within(ref_axis: np.ndarray, axes: np.ndarray, rules: PairRules) -> np.ndarray:
    """(...) bool: the optical axes (unit, (..., 3)) are within max_axis_angle_deg of the reference's."""
    return np.einsum("...j,...j->...", axes, ref_axis) >= np.cos(np.radians(rules.max_axis_angle_deg))


def sideways(ref_centre: np.ndarray, ref_axis: np.ndarray, centres: np.ndarray, rules: PairRules) -> np.ndarray:
    """(...) bool: the baseline from the reference runs at most max_forward along its optical axis."""
    base = centres - ref_centre
    return np.abs(np.einsum("...j,...j->...", base, ref_axis)) <= rules.max_forward * np.linalg.norm(base, axis=-1)


def stereo_pair(point: np.ndarray, ref_centre: np.ndarray, ref_axis: np.ndarray, centres: np.ndarray,
                axes: np.ndarray, rules: PairRules) -> np.ndarray:
    """(...) bool: each view (centres, unit optical axes) is a stereo partner of the reference view on the
    point by the rules (all arrays broadcast over (..., 3), world ENU)."""
    par = parallax_deg(point, ref_centre, centres)
    ok = (par >= rules.min_parallax_deg) & (par <= rules.max_parallax_deg)
    return ok & axes_within(ref_axis, axes, rules) & sideways(ref_centre, ref_axis, centres, rules)
