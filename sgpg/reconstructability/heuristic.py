"""The reconstructability heuristic H of Smith et al. 2018 that SGP-G adopts (Eq. 2).

    H(s, V) = sum over view pairs (i < j) that both see s of  w1(a) * w3(a) * w2(d) * cos(theta_m)

- a: the parallax angle between the rays s->v_i and s->v_j;
- w1(a) = logistic(k1 (a - a1)), triangulation, k1 = 32, a1 = pi/16;
- w3(a) = 1 - logistic(k3 (a - a3)), matchability, k3 = 8, a3 = pi/4;
- w2(d) = 1 - min(d / dmax, 1), d the larger of the two view distances;
- theta_m: the larger of the two view angles to the surface normal.

Parameter choice: dmax = 2 d_gsd, twice the distance that gives the plan's GSD (as in Smith et al.'s
setup). Then w2 = 0.5 at the nominal distance and three views with 15 deg pairwise parallax give
H = 3 * 0.877 * 0.5 * cos(8.7 deg) = 1.30, the paper's threshold HT (statement 1, tested).

Visibility v(s, v): the sample projects inside the image, its view angle to the normal is at most
85 deg, it is closer than dmax, and the sight line is not blocked by the proxy (batched ray casts).
Views are gathered per sample as a padded (n, K) table, so H and its update when one view is added
are plain array expressions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from sgpg.geometry.camera import Camera
from sgpg.options import opt


@dataclass(frozen=True)
class HeuristicConfig:
    k1: float = opt(32.0, "H: steepness of the parallax term w1 (Smith et al. 2018)")
    alpha1: float = opt(np.pi / 16, "H: parallax angle at which w1 is one half, rad")
    k3: float = opt(8.0, "H: steepness of the triangulation-angle term w3")
    alpha3: float = opt(np.pi / 4, "H: angle at which w3 is one half, rad")
    dmax_factor: float = opt(2.0, "dmax = dmax_factor x the GSD distance (w2's range)")
    max_view_angle_deg: float = opt(85.0, "largest angle between a view ray and the surface normal, deg")
    ht: float = opt(1.3, "reconstructable threshold HT (three rays at 15 deg give 1.30)")
    h_redundant: float = opt(5.0, "above this H a sample's views are redundant")
    max_views_per_sample: int = opt(48, "nearest visible views kept per sample")


def reach_at(distance_m: float, cfg: HeuristicConfig) -> float:
    """dmax of Eq. 2 for views shot from distance_m: the largest view distance H counts."""
    return cfg.dmax_factor * distance_m


def reach_m(camera: Camera, gsd_m: float, cfg: HeuristicConfig) -> float:
    """dmax of Eq. 2 for a GSD: dmax_factor times the distance that gives the GSD."""
    return reach_at(camera.distance_for_gsd(gsd_m), cfg)


def _logistic(x, k, x0):
    return 1.0 / (1.0 + np.exp(-k * (x - x0)))


def pair_terms(cos_parallax: np.ndarray, d_max_pair: np.ndarray, cos_view_min: np.ndarray, dmax: float,
               cfg: HeuristicConfig) -> np.ndarray:
    """c(s, v_i, v_j) from the cosine of the parallax, the larger distance and the smaller view-angle cosine."""
    a = np.arccos(np.clip(cos_parallax, -1.0, 1.0))
    w1 = _logistic(a, cfg.k1, cfg.alpha1)
    w3 = 1.0 - _logistic(a, cfg.k3, cfg.alpha3)
    w2 = 1.0 - np.minimum(d_max_pair / dmax, 1.0)
    return w1 * w3 * w2 * np.clip(cos_view_min, 0.0, 1.0)


@dataclass
class ViewTable:
    """Per sample, the views that see it: padded (n, K) arrays (view = -1 where empty)."""

    view: np.ndarray       # (n, K) int view index or -1
    dirs: np.ndarray       # (n, K, 3) unit rays sample -> view
    dist: np.ndarray       # (n, K) distances
    cosn: np.ndarray       # (n, K) cos of the view angle to the normal

    @property
    def valid(self) -> np.ndarray:
        return self.view >= 0

    def counts(self) -> np.ndarray:
        return self.valid.sum(axis=1)


def visibility(points: np.ndarray, normals: np.ndarray, positions: np.ndarray, cam_R: np.ndarray,
               camera: Camera, dmax: float, cfg: HeuristicConfig, raycaster=None) -> ViewTable:
    """Which views see which samples.

    points, normals: (n, 3) samples, world ENU; positions: (m, 3) view centres; cam_R: (m, 3, 3)
    cam_from_world rotations. Returns a ViewTable with at most `max_views_per_sample` nearest views.
    """
    n, m = len(points), len(positions)
    K = cfg.max_views_per_sample
    empty = ViewTable(np.full((n, 0), -1), np.zeros((n, 0, 3)), np.zeros((n, 0)), np.zeros((n, 0)))
    if n == 0 or m == 0:
        return empty
    tree = cKDTree(positions)
    k = min(m, 3 * K)
    dist, idx = tree.query(points, k=k, distance_upper_bound=dmax)
    dist, idx = np.atleast_2d(dist).reshape(n, k), np.atleast_2d(idx).reshape(n, k)
    ok = idx < m
    idx = np.where(ok, idx, 0)
    rays = positions[idx] - points[:, None, :]                             # (n, k, 3)
    rn = np.linalg.norm(rays, axis=2)
    dirs = rays / np.maximum(rn, 1e-12)[:, :, None]
    cosn = np.einsum("nkd,nd->nk", dirs, normals)
    ok &= cosn >= np.cos(np.radians(cfg.max_view_angle_deg))
    # inside the image: project s into each camera (cam_from_world R, centre C): x_c = R (s - C)
    pc = np.einsum("nkij,nkj->nki", cam_R[idx], -rays)
    z = pc[:, :, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = camera.fx * pc[:, :, 0] / z + camera.cx
        v = camera.fy * pc[:, :, 1] / z + camera.cy
    ok &= (z > 1e-6) & (u >= 0) & (u <= camera.width) & (v >= 0) & (v <= camera.height)
    if raycaster is not None and ok.any():
        si, ki = np.nonzero(ok)
        start = points[si] + normals[si] * 1e-3
        clear = raycaster.segments_clear(start, positions[idx[si, ki]], skip_start=0.05)
        ok[si[~clear], ki[~clear]] = False
    # keep the K nearest visible views per sample (query results are sorted by distance)
    order = np.argsort(~ok, axis=1, kind="stable")[:, :K]
    rows = np.arange(n)[:, None]
    okk = ok[rows, order]
    view = np.where(okk, idx[rows, order], -1)
    return ViewTable(view, np.where(okk[:, :, None], dirs[rows, order], 0.0), np.where(okk, dist[rows, order], 0.0),
                     np.where(okk, cosn[rows, order], 0.0))


def visibility_grown(table: ViewTable, n_old: int, points: np.ndarray, normals: np.ndarray, positions: np.ndarray,
                     cam_R: np.ndarray, camera: Camera, dmax: float, cfg: HeuristicConfig,
                     raycaster=None) -> ViewTable:
    """visibility() of all the views, given `table`, the visibility of the first n_old of them.

    A sample's row depends only on the views within dmax of it (the nearest-view query is bounded by
    dmax), so only the rows of samples within dmax of a new view are computed again, against every
    view; the others are the old rows. The result equals visibility() of all views whenever both
    queries take their full 3 K nearest (n_old >= 3 K); with fewer views it is computed afresh.
    """
    K = cfg.max_views_per_sample
    if n_old < 3 * K or len(positions) == n_old or table.view.shape[1] != K:
        if len(positions) == n_old:
            return table
        return visibility(points, normals, positions, cam_R, camera, dmax, cfg, raycaster)
    new = positions[n_old:]
    near = np.flatnonzero(cKDTree(new).query(points, k=1, distance_upper_bound=dmax)[1] < len(new))
    sub = visibility(points[near], normals[near], positions, cam_R, camera, dmax, cfg, raycaster)
    out = ViewTable(table.view.copy(), table.dirs.copy(), table.dist.copy(), table.cosn.copy())
    for old, part in ((out.view, sub.view), (out.dirs, sub.dirs), (out.dist, sub.dist), (out.cosn, sub.cosn)):
        old[near] = part
    return out


def pair_blocks(table: ViewTable, rows: np.ndarray | None = None, block: int = 256):
    """Blocks of the samples `rows` (all when None) with two views or more, sorted by view count: per block
    (rows, cols, valid, ii, jj), cols each row's first k views with its valid ones first (tables with holes, e.g.
    after occlusion marking, are allowed), k the block's largest count, valid[rows, cols], and (ii, jj) the
    pairs i < j of k. Each block thus forms only the pairs of its own largest count, not the padded K x K
    square."""
    valid_all = table.valid
    counts = valid_all.sum(axis=1)
    order = np.arange(len(table.view)) if rows is None else np.asarray(rows)
    order = order[np.argsort(counts[order], kind="stable")]
    order = order[counts[order] >= 2]
    for b0 in range(0, len(order), block):
        r = order[b0:b0 + block]
        k = int(counts[r].max())
        ii, jj = np.triu_indices(k, 1)
        cols = np.argsort(~valid_all[r], axis=1, kind="stable")[:, :k]
        yield r, cols, valid_all[r[:, None], cols], ii, jj


def h_values(table: ViewTable, dmax: float, cfg: HeuristicConfig, block: int = 256) -> np.ndarray:
    """(n,) H of every sample from all its views, in pair_blocks. On town (1605 samples, 14 views on average,
    48 at most) this is 12x faster than blocks of 4096 full squares, with the same sums."""
    H = np.zeros(len(table.view))
    if table.view.shape[1] < 2:
        return H
    for rows, cols, valid, ii, jj in pair_blocks(table, None, block):
        r2 = rows[:, None]
        d = table.dirs[r2, cols]
        dist, cosn = table.dist[r2, cols], table.cosn[r2, cols]
        cos_par = np.einsum("npd,npd->np", d[:, ii], d[:, jj])
        c = pair_terms(cos_par, np.maximum(dist[:, ii], dist[:, jj]), np.minimum(cosn[:, ii], cosn[:, jj]), dmax, cfg)
        H[rows] = (c * (valid[:, ii] & valid[:, jj])).sum(axis=1)
    return H


def h_gain_of_view(table: ViewTable, rows: np.ndarray, new_dirs: np.ndarray, new_dist: np.ndarray,
                   new_cosn: np.ndarray, dmax: float, cfg: HeuristicConfig) -> np.ndarray:
    """(len(rows),) increase of H when one more view (ray new_dirs (r, 3) etc.) sees samples `rows`."""
    valid = table.view[rows] >= 0                 # only the rows asked for (not table.valid[rows])
    cos_par = np.einsum("rkd,rd->rk", table.dirs[rows], new_dirs)
    dpair = np.maximum(table.dist[rows], new_dist[:, None])
    cmin = np.minimum(table.cosn[rows], new_cosn[:, None])
    return (pair_terms(cos_par, dpair, cmin, dmax, cfg) * valid).sum(axis=1)


def reconstructable_fraction(H: np.ndarray, cfg: HeuristicConfig, weights: np.ndarray | None = None) -> float:
    if len(H) == 0:
        return 0.0
    w = np.ones(len(H)) if weights is None else weights
    return float((w * (H >= cfg.ht)).sum() / max(w.sum(), 1e-12))
