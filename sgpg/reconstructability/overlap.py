"""The overlap models of section 3.2.3 (Eq. 4, Fig. 5a/5b).

Polygon model: nine nadir views on a grid (-d_f, 0, d_f) x (-d_s, 0, d_s) at d_m = f GSD over a
plane, with d_f = (1 - B) w GSD and d_s = (1 - A) h GSD; S is the central cell
[-d_f/2, d_f/2] x [-d_s/2, d_s/2], sampled densely: 64 x 64 cell centres, fine enough to see the
1% coverage gap that opens at the centre of S just below 50% (a 24 x 24 grid misses it) and never
exactly on an image border. The optimal overlap (Eq. 4) is the pair (B, A), searched from 66% down
to 33%, that keeps every H over S at least HT with the least total excess sum(H - HT): first the
equal pair (the paper's search), then each of B and A lowered alone while feasible. GSD only scales
the model, so it is solved at GSD = 1.

Line model: two half-planes meeting at an edge with dihedral angle theta (through free space, see
sgpg.primitives.extract). Each face carries its polygon viewpoints (rows at d_s/2, 3 d_s/2, ... from the
edge, columns every d_f) and the edge its line viewpoints (every d_f along the average normal). S is
the strip within d_s/2 of the edge on both faces over the central column. A sight line that crosses
the other face is occluded. `line_reconstructable_range` scans theta for min H >= HT.

Face rows start on the edge (ROW0 = 0), as the planner's edge-to-edge sampling places them. The
model then gives theta in (90, 330) deg at 50% for the P4RTK, M300/P1 and UrbanScene cameras; the
paper states (75, 270). Below 90 deg the nearest face viewpoints fall behind the other face (the
model does not adjust viewpoints as the planner does); above 270 deg our edge rows still see each
face's strip head-on, where the paper's line viewpoints alone become too oblique. The planner uses
the range this model computes for its camera and overlap, not the paper's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.geometry.camera import Camera
from sgpg.geometry.orientation import world_from_cam, yaw_pitch_of
from sgpg.reconstructability.heuristic import HeuristicConfig, h_values, reach_at, visibility

ROW0 = 0.0   # first polygon row on the boundary (edge-to-edge grid, sgpg.primitives.sampling)
SEARCH = np.round(np.arange(0.66, 0.33 - 1e-9, -0.01), 2)


@dataclass(frozen=True)
class OverlapResult:
    forward: float
    side: float
    h_min: float
    h_mean: float
    feasible: bool


def _views_looking(positions: np.ndarray, targets: np.ndarray, nadir_yaw: float = 0.0) -> np.ndarray:
    """(m, 3, 3) cam_from_world rotations for views at positions looking at targets."""
    yaw, pitch = yaw_pitch_of(targets - positions, nadir_yaw=nadir_yaw)
    return np.transpose(world_from_cam(yaw, pitch), (0, 2, 1))


def _h_over(points, normals, positions, cam_R, camera, dm, cfg):
    dmax = reach_at(dm, cfg)
    table = visibility(points, normals, positions, cam_R, camera, dmax, cfg)
    return h_values(table, dmax, cfg)


def polygon_model_h(camera: Camera, forward: float, side: float, cfg: HeuristicConfig = HeuristicConfig(),
                    n_grid: int = 64) -> np.ndarray:
    """H of the dense samples of the central region S for the 9-view model (GSD = 1)."""
    dm = camera.fx
    df, ds = camera.spacing(1.0, forward, side)                 # GSD = 1: pixels
    vx, vy = np.meshgrid([-df, 0.0, df], [-ds, 0.0, ds])
    positions = np.c_[vx.ravel(), vy.ravel(), np.full(9, dm)]
    cam_R = _views_looking(positions, positions - [0, 0, dm])
    g = (np.arange(n_grid) + 0.5) / n_grid - 0.5
    sx, sy = np.meshgrid(g * df, g * ds)
    pts = np.c_[sx.ravel(), sy.ravel(), np.zeros(sx.size)]
    return _h_over(pts, np.tile([0.0, 0.0, 1.0], (len(pts), 1)), positions, cam_R, camera, dm, cfg)


def optimal_overlap(camera: Camera, cfg: HeuristicConfig = HeuristicConfig(), n_grid: int = 64) -> OverlapResult:
    """Eq. 4: the overlap pair in 66%..33% keeping H >= HT over S with the least excess."""
    cache: dict = {}

    def evaluate(b, a):
        if (b, a) not in cache:
            cache[(b, a)] = polygon_model_h(camera, b, a, cfg, n_grid)
        return cache[(b, a)]

    def feasible(b, a):
        return evaluate(b, a).min() >= cfg.ht

    equal = [o for o in SEARCH if feasible(o, o)]
    if not equal:
        H = evaluate(SEARCH[0], SEARCH[0])
        return OverlapResult(float(SEARCH[0]), float(SEARCH[0]), float(H.min()), float(H.mean()), False)
    # feasibility grows with overlap, so the lowest feasible equal pair, then each side alone
    o = min(equal)
    b = min([x for x in SEARCH if x <= o and feasible(x, o)], default=o)
    a = min([x for x in SEARCH if x <= o and feasible(b, x)], default=o)
    candidates = [(float((evaluate(*p) - cfg.ht).sum()), p) for p in {(o, o), (b, o), (b, a)} if feasible(*p)]
    _, (b, a) = min(candidates)
    H = evaluate(b, a)
    return OverlapResult(float(b), float(a), float(H.min()), float(H.mean()), True)


def line_model_h(camera: Camera, theta_deg: float, forward: float, side: float,
                 cfg: HeuristicConfig = HeuristicConfig(), n_grid: int = 12) -> np.ndarray:
    """H of the samples on the edge strip of two faces meeting at dihedral angle theta (GSD = 1)."""
    dm = camera.fx
    df, ds = camera.spacing(1.0, forward, side)                 # GSD = 1: pixels
    h = np.radians(theta_deg) / 2
    faces = []
    for sgn in (1.0, -1.0):
        u = np.array([0.0, sgn * np.sin(h), np.cos(h)])        # in-face direction away from the edge
        n = np.array([0.0, -sgn * np.cos(h), np.sin(h)])       # face normal, into free space
        faces.append((u, n))
    avg = faces[0][1] + faces[1][1]
    avg = avg / np.linalg.norm(avg) if np.linalg.norm(avg) > 1e-9 else np.array([0.0, 0.0, 1.0])
    cols = np.arange(-2, 3) * df
    pos, tgt = [], []
    for u, n in faces:
        for r in range(3):
            t = np.c_[cols, np.zeros((5, 2))] + (ROW0 + r) * ds * u
            pos.append(t + dm * n)
            tgt.append(t)
    t = np.c_[cols, np.zeros((5, 2))]
    pos.append(t + dm * avg)
    tgt.append(t)
    positions, targets = np.concatenate(pos), np.concatenate(tgt)
    cam_R = _views_looking(positions, targets)
    g = (np.arange(n_grid) + 0.5) / n_grid
    pts, nors, face_of = [], [], []
    for k, (u, n) in enumerate(faces):
        gx, gu = np.meshgrid((g - 0.5) * df, g * ds / 2)
        p = np.c_[gx.ravel(), np.zeros((gx.size, 2))] + gu.ravel()[:, None] * u
        pts.append(p)
        nors.append(np.tile(n, (len(p), 1)))
        face_of.append(np.full(len(p), k))
    pts, nors, face_of = np.concatenate(pts), np.concatenate(nors), np.concatenate(face_of)
    dmax = reach_at(dm, cfg)
    table = visibility(pts, nors, positions, cam_R, camera, dmax, cfg)
    # occlusion by the other face: does the ray s -> v cross the other half-plane?
    for k, (u, n) in enumerate(faces):
        other_u, other_n = faces[1 - k]
        rows = np.flatnonzero(face_of == k)
        ray = table.dirs[rows]                                        # (r, K, 3)
        denom = np.einsum("rkd,d->rk", ray, other_n)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_hit = -(pts[rows] @ other_n)[:, None] / denom
        with np.errstate(invalid="ignore"):
            hit = pts[rows][:, None, :] + t_hit[:, :, None] * ray
        on_face = (hit @ other_u) > 1e-9
        blocked = (t_hit > 1e-6) & (t_hit < table.dist[rows] * (1 - 1e-6)) & on_face & np.isfinite(t_hit)
        table.view[rows[:, None].repeat(blocked.shape[1], 1)[blocked], np.nonzero(blocked)[1]] = -1
    return h_values(table, dmax, cfg)


def line_reconstructable_range(camera: Camera, forward: float = 0.5, side: float = 0.5,
                               cfg: HeuristicConfig = HeuristicConfig(), step: float = 5.0) -> tuple[float, float]:
    """(low, high): the widest run of theta around 180 deg with min H >= HT over the edge strip."""
    thetas = np.arange(30.0, 330.0 + 1e-9, step)
    ok = np.array([line_model_h(camera, t, forward, side, cfg).min() >= cfg.ht for t in thetas])
    i = int(np.argmin(np.abs(thetas - 180.0)))
    if not ok[i]:
        return (float("nan"), float("nan"))
    lo, hi = i, i
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < len(ok) - 1 and ok[hi + 1]:
        hi += 1
    return float(thetas[lo]), float(thetas[hi])
