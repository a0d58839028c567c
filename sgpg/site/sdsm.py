"""SDSM: the Shaped Digital Surface Model of section 3.1.2, a simplified occupancy map for safety.

An m x n grid on XY (1 m by default). The paper's rule (`conservative=False`): the proxy's highest
surface is sampled at the grid corners by ray casting and each cell takes the maximum of its four
corners; the safety surface is the heights dilated horizontally by a disc of radius `margin_m`, plus
`margin_m` vertically. A thin object between corners (a parapet, a mast) is missed that way, and a
point above that surface can still come closer than the margin to the proxy.

Our default (`conservative=True`) makes the margin a guarantee: each cell takes the highest point of
the part of every proxy triangle that lies in it (sgpg.site.rasterise), and the dilation disc's radius is
the margin plus a cell diagonal, so that any point above the safety surface is at least `margin_m`
from every point of the proxy in 3D (a proxy point within the margin horizontally lies in a cell
whose centre is within margin + diagonal, and is at least the margin lower). The grid extends a
margin and two cells beyond the proxy so that the dilation is complete at its edges.

A point is inside the obstacle when its z is below the safety surface at its XY. Outside the grid
the ground (z = ground_z) is assumed. Being 2.5D, the space under overhangs and bridges counts as
obstacle: conservative for flight, and the reason sight lines are checked against the proxy mesh
itself (sgpg.geometry.raycast), not the SDSM.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
import scipy.ndimage
import trimesh

from sgpg.constants import DEFAULT_MARGIN_M
from sgpg.errors import InputError
from sgpg.geometry.raycast import Raycaster
from sgpg.options import opt
from sgpg.site.rasterise import max_height_grid

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SDSMConfig:
    cell_m: float = opt(1.0, "SDSM cell size, m (the paper's 1 m)")
    margin_m: float | None = opt(None, "safety margin around the proxy, m (default 2, raised to cover the proxy's "
                                 "recorded deficit when it exceeds half of it)", flag="margin", metavar="M")
    conservative: bool = opt(True, "exact per-cell maxima and a dilation that makes the margin a 3D guarantee "
                             "(false: the paper's corner sampling)")
    pad_m: float = opt(0.0, "extra grid around the proxy's bounds, m")


@dataclass(frozen=True)
class SDSM:
    origin: np.ndarray        # (2,) float, XY of cell (0, 0)'s lower-left corner
    cell_m: float
    height: np.ndarray        # (rows=ny, cols=nx) float, cell elevation (max of 4 corners)
    safe: np.ndarray          # (ny, nx) float, height dilated by the margin plus the margin
    ground_z: float
    margin_m: float
    extent: np.ndarray | None = None     # (2, 2) XY min and max of the proxy (the grid reaches beyond it)

    @property
    def shape(self) -> tuple[int, int]:
        return self.height.shape

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ij = np.floor((xy[:, :2] - self.origin) / self.cell_m).astype(np.int64)
        ny, nx = self.height.shape
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < nx) & (ij[:, 1] >= 0) & (ij[:, 1] < ny)
        return np.clip(ij[:, 1], 0, ny - 1), np.clip(ij[:, 0], 0, nx - 1), ok

    def surface(self, xy: np.ndarray, safe: bool = True) -> np.ndarray:
        """(n,) float elevation (safety surface if `safe`) at points xy (n, >=2)."""
        r, c, ok = self._cells(np.asarray(xy, float).reshape(-1, np.shape(xy)[-1]))
        grid = self.safe if safe else self.height
        outside = self.ground_z + (self.margin_m if safe else 0.0)
        return np.where(ok, grid[r, c], outside)

    def inside(self, points: np.ndarray, margin: bool = True) -> np.ndarray:
        """(n,) bool: points (n, 3) world ENU lie inside the obstacle (with the safety margin)."""
        points = np.atleast_2d(points)
        return points[:, 2] < self.surface(points, safe=margin)

    def segments_clear(self, a: np.ndarray, b: np.ndarray, margin: bool = True,
                       step: float | None = None) -> np.ndarray:
        """(n,) bool: every sample of segment a->b (n, 3) lies outside the obstacle.

        Sampled at a step no longer than half a cell (so no cell is skipped), both ends included.
        """
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        step = min(step or self.cell_m / 2, self.cell_m / 2)
        length = np.linalg.norm(b - a, axis=1)
        out = np.ones(len(a), bool)
        # segments of similar length together, at most ~1M sample points per batch (bounded memory)
        order = np.argsort(length, kind="stable")
        ks = np.maximum(1, np.ceil(length[order] / step)).astype(np.int64)
        start = 0
        while start < len(order):
            window = ks[start:start + 500_000]            # a batch holds at most 1M points, >= 2 per segment
            size = np.arange(1, len(window) + 1) * (window + 1)                # points if the batch ends here
            n_fit = max(1, int(np.searchsorted(size, 1_000_000, side="right")))
            sel = order[start:start + n_fit]
            k = int(ks[start + len(sel) - 1])
            # each segment at its own step (later samples repeat its end), so that the answer for
            # a segment never depends on which others are checked with it
            own = ks[start:start + len(sel)]
            t = np.minimum(np.arange(k + 1)[None, :] / own[:, None], 1.0)          # (m, k+1)
            pts = a[sel, None, :] + (b - a)[sel, None, :] * t[:, :, None]          # (m, k+1, 3)
            blocked = self.inside(pts.reshape(-1, 3), margin).reshape(len(sel), k + 1)
            out[sel] = ~blocked.any(axis=1)
            start += n_fit
        return out


def cell_max_of_corners(corners: np.ndarray) -> np.ndarray:
    """(ny, nx) cell elevations from (ny+1, nx+1) corner elevations: the max of each cell's 4 corners."""
    return np.maximum.reduce([corners[:-1, :-1], corners[:-1, 1:], corners[1:, :-1], corners[1:, 1:]])


def build_sdsm(mesh: trimesh.Trimesh, config: SDSMConfig = SDSMConfig(), ground_z: float | None = None,
               raycaster: Raycaster | None = None) -> SDSM:
    """The SDSM of a proxy mesh (world ENU metres)."""
    if config.margin_m is None:
        config = replace(config, margin_m=DEFAULT_MARGIN_M)
    if config.cell_m <= 0 or config.margin_m < 0:
        raise InputError(f"SDSM cell must be > 0 and margin >= 0 (got {config.cell_m}, {config.margin_m})")
    lo, hi = mesh.bounds
    ground = float(lo[2]) if ground_z is None else float(ground_z)
    cell = config.cell_m
    pad = max(config.pad_m, config.margin_m + 2 * cell) if config.conservative else config.pad_m
    origin = np.floor((lo[:2] - pad) / cell) * cell
    nx = int(np.ceil((hi[0] + pad - origin[0]) / cell))
    ny = int(np.ceil((hi[1] + pad - origin[1]) / cell))
    if config.conservative:
        height = max_height_grid(np.asarray(mesh.triangles), origin, cell, (ny, nx), ground)
        reach = config.margin_m + np.sqrt(2.0) * cell
    else:
        rc = raycaster or Raycaster(mesh)
        gx, gy = np.meshgrid(origin[0] + cell * np.arange(nx + 1), origin[1] + cell * np.arange(ny + 1))
        height = cell_max_of_corners(np.nan_to_num(rc.heights(gx, gy, z_top=float(hi[2]) + 1.0), nan=ground))
        reach = config.margin_m + 0.5 * cell
    r = int(np.ceil(reach / cell))
    if config.margin_m > 0 and r > 0:
        yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
        disc = (xx ** 2 + yy ** 2) * cell ** 2 <= reach ** 2
        dilated = scipy.ndimage.grey_dilation(height, footprint=disc, mode="nearest")
    else:
        dilated = height
    log.info("SDSM %d x %d cells of %.2f m, max %.1f m", nx, ny, config.cell_m, height.max())
    return SDSM(origin, cell, height, dilated + config.margin_m, ground, config.margin_m, np.array([lo[:2], hi[:2]]))
