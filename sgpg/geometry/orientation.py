"""Camera orientation: (heading, gimbal pitch) <-> rotations, and the paper's Eq. 1.

Conventions (docs/ARCHITECTURE.md, "Frames and units"): world ENU; camera axes OpenCV (x right, y down, z forward). Heading
`yaw` is clockwise from north; gimbal `pitch` is 0 level, -90 straight down; roll is 0.
At yaw = pitch = 0 the camera looks north (+y) with its x axis pointing east.

Eq. 1 of the paper builds the rotation by two Rodrigues rotations: R1 turns the initial sight
(north) onto the photographic sight -n; R2 then turns the image's horizontal axis (after R1) onto
sight x Z, which makes the image horizon level. Decomposing R2 R1 gives (yaw, pitch, roll) with roll
exactly 0 when the decomposition is right; `eq1_yaw_pitch` asserts that.
"""

from __future__ import annotations

import numpy as np

from sgpg.constants import TOL
from sgpg.errors import PlanningError

NORTH = np.array([0.0, 1.0, 0.0])
EAST = np.array([1.0, 0.0, 0.0])
UP = np.array([0.0, 0.0, 1.0])
# world_from_cam at yaw = pitch = 0: columns are the camera axes x (east), y (down), z (north)
R_BASE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def direction(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(..., 3) unit optical axes for yaw, pitch in radians."""
    yaw, pitch = np.asarray(yaw, float), np.asarray(pitch, float)
    return np.stack([np.sin(yaw) * np.cos(pitch), np.cos(yaw) * np.cos(pitch), np.sin(pitch)], axis=-1)


def world_from_cam(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations whose columns are the camera's x, y, z axes in world ENU (roll 0)."""
    yaw, pitch = np.asarray(yaw, float), np.asarray(pitch, float)
    z = direction(yaw, pitch)
    x = np.stack([np.cos(yaw), -np.sin(yaw), np.zeros_like(yaw)], axis=-1)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def cam_from_world(position: np.ndarray, yaw: float, pitch: float) -> np.ndarray:
    """(3, 4) cam_from_world [R | t] of a camera at `position` (3,) world."""
    R = world_from_cam(yaw, pitch).T
    return np.concatenate([R, (-R @ np.asarray(position, float))[:, None]], axis=1)


def yaw_pitch_of(dirs: np.ndarray, nadir_yaw: float | np.ndarray = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Heading and pitch (radians) of optical axes dirs (n, 3). Straight up/down get `nadir_yaw`.

    Yaw is wrapped to (-pi, pi].
    """
    d = np.atleast_2d(dirs) / np.linalg.norm(np.atleast_2d(dirs), axis=1, keepdims=True)
    horiz = np.hypot(d[:, 0], d[:, 1])
    yaw = np.where(horiz > 1e-9, np.arctan2(d[:, 0], d[:, 1]), nadir_yaw)
    yaw = np.where(yaw <= -np.pi, yaw + 2 * np.pi, yaw)
    pitch = np.arctan2(d[:, 2], horiz)
    return yaw, pitch


def rodrigues(a: np.ndarray, b: np.ndarray, half_turn_axis: np.ndarray | None = None) -> np.ndarray:
    """Rod(a, b): the rotation about a x b that turns unit vector a onto unit vector b (3, 3).

    When a and b are opposite the axis is undefined: `half_turn_axis` (perpendicular to a) is used,
    or else any perpendicular axis.
    """
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # antiparallel: half turn about the given axis, or any axis perpendicular to a
        perp = half_turn_axis if half_turn_axis is not None else np.cross(a, EAST if abs(a[0]) < 0.9 else NORTH)
        perp /= np.linalg.norm(perp)
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def decompose(world_from_cam_R: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in radians of a world_from_cam rotation (camera axes as columns).

    Heading comes from the camera's x axis (level when roll is 0), so it stays defined for nadir
    views, where the optical axis has no horizontal direction.
    """
    x, z = world_from_cam_R[:, 0], world_from_cam_R[:, 2]
    yaw = float(np.arctan2(-x[1], x[0]))
    if yaw <= -np.pi:
        yaw += 2 * np.pi
    pitch = float(np.arctan2(z[2], np.hypot(z[0], z[1])))
    roll = float(np.arcsin(np.clip(x[2], -1.0, 1.0)))
    return yaw, pitch, roll


def eq1_yaw_pitch(normal: np.ndarray, nadir_yaw: float = 0.0) -> tuple[float, float]:
    """The paper's Eq. 1 for one target normal n: sight -n, returns (yaw, pitch) in radians.

    Raises PlanningError if the decomposition leaves a roll (it never should: the paper's check).
    """
    sight = -np.asarray(normal, float) / np.linalg.norm(normal)
    R1 = rodrigues(NORTH, sight)
    level = np.cross(sight, UP)
    if np.linalg.norm(level) < 1e-9:          # looking straight up or down: heading is free
        level = np.array([np.cos(nadir_yaw), -np.sin(nadir_yaw), 0.0])
    R2 = rodrigues(R1 @ EAST, level, half_turn_axis=sight)
    yaw, pitch, roll = decompose(R2 @ R1 @ R_BASE)
    if abs(roll) > TOL.roll_rad:
        raise PlanningError(f"Eq. 1 decomposition left roll {np.degrees(roll):.3g} deg for normal {normal}")
    return yaw, pitch
