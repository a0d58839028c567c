"""Conservative rasterisation of a triangle mesh into a height grid: each cell takes the highest point
of the part of every triangle that lies in it.

A triangle's height is linear over it, so its maximum over the convex polygon "triangle clipped to
the cell square" is reached at one of that polygon's vertices: a triangle vertex inside the square, a
square corner inside the triangle (in plan), or a crossing of a triangle edge with a square edge.
All three kinds of candidates are computed for every (triangle, cell) pair of overlapping bounding
boxes, vectorised in chunks. Unlike sampling at grid corners, nothing thin between corners (a
parapet, a mast, a wall seen edge-on) is missed.
"""

from __future__ import annotations

import numpy as np

EPS = 1e-9
CHUNK = 200_000          # (triangle, cell) pairs per vectorised batch


def _pairs(tri_xy: np.ndarray, origin: np.ndarray, cell: float, shape: tuple[int, int]):
    """(triangle index, row, col) of every cell its plan bounding box touches."""
    ny, nx = shape
    lo = np.floor((tri_xy.min(axis=1) - origin) / cell).astype(np.int64)
    hi = np.floor((tri_xy.max(axis=1) - origin) / cell).astype(np.int64)
    lo = np.clip(lo, 0, [nx - 1, ny - 1])
    hi = np.clip(hi, 0, [nx - 1, ny - 1])
    w, h = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    counts = w * h
    t = np.repeat(np.arange(len(tri_xy)), counts)
    k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    col = lo[t, 0] + k % w[t]
    row = lo[t, 1] + k // w[t]
    return t, row, col


def _candidates(tri: np.ndarray, x0, y0, x1, y1) -> np.ndarray:
    """(m,) highest candidate z of each pair's triangle (m, 3, 3) within its square; -inf if they do not meet."""
    best = np.full(len(tri), -np.inf)
    px, py, pz = tri[:, :, 0], tri[:, :, 1], tri[:, :, 2]
    # (a) triangle vertices inside the square
    inside = (px >= x0[:, None] - EPS) & (px <= x1[:, None] + EPS) & (py >= y0[:, None] - EPS) & (py <= y1[:, None] + EPS)
    best = np.maximum(best, np.where(inside, pz, -np.inf).max(axis=1))
    # (b) square corners inside the triangle (plan barycentrics; skipped for triangles vertical in plan)
    ax, ay, bx, by, cx, cy = px[:, 0], py[:, 0], px[:, 1], py[:, 1], px[:, 2], py[:, 2]
    det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
    ok = np.abs(det) > EPS
    safe = np.where(ok, det, 1.0)
    for qx, qy in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
        l1 = ((by - cy) * (qx - cx) + (cx - bx) * (qy - cy)) / safe
        l2 = ((cy - ay) * (qx - cx) + (ax - cx) * (qy - cy)) / safe
        l3 = 1 - l1 - l2
        hit = ok & (l1 >= -EPS) & (l2 >= -EPS) & (l3 >= -EPS)
        best = np.maximum(best, np.where(hit, l1 * pz[:, 0] + l2 * pz[:, 1] + l3 * pz[:, 2], -np.inf))
    # (c) triangle edges crossing the square's edge lines
    for i, j in ((0, 1), (1, 2), (2, 0)):
        dx, dy, dz = px[:, j] - px[:, i], py[:, j] - py[:, i], pz[:, j] - pz[:, i]
        for line, d_line, lo, hi, on_x in ((x0, dx, y0, y1, True), (x1, dx, y0, y1, True),
                                           (y0, dy, x0, x1, False), (y1, dy, x0, x1, False)):
            start = px[:, i] if on_x else py[:, i]
            s = np.where(np.abs(d_line) > EPS, (line - start) / np.where(np.abs(d_line) > EPS, d_line, 1.0), -1.0)
            other = (py[:, i] + s * dy) if on_x else (px[:, i] + s * dx)
            hit = (s >= -EPS) & (s <= 1 + EPS) & (other >= lo - EPS) & (other <= hi + EPS)
            best = np.maximum(best, np.where(hit, pz[:, i] + s * dz, -np.inf))
    return best


def max_height_grid(triangles: np.ndarray, origin: np.ndarray, cell: float, shape: tuple[int, int],
                    floor: float) -> np.ndarray:
    """(ny, nx) highest proxy point per cell (at least `floor`); triangles (n, 3, 3) world ENU,
    origin the XY of cell (0, 0)'s lower-left corner."""
    grid = np.full(shape, float(floor))
    t, row, col = _pairs(triangles[:, :, :2], np.asarray(origin, float), cell, shape)
    for s in range(0, len(t), CHUNK):
        sl = slice(s, s + CHUNK)
        x0 = origin[0] + col[sl] * cell
        y0 = origin[1] + row[sl] * cell
        z = _candidates(triangles[t[sl]], x0, y0, x0 + cell, y0 + cell)
        np.maximum.at(grid, (row[sl], col[sl]), z)
    return grid
