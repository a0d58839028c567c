"""Voxel means: one point per occupied voxel of an absolute grid (cells floor(p / voxel)), the weighted
centroid of the points in it, with the weighted mean of any values carried along (colours).

Because a centroid lies in its own voxel, fusing centroids (weighted by their counts) with new points
gives the centroids of all the points at once: dense fusion runs in chunks with bounded memory
(eval.reconstruction.dense) and gives the cloud a single pass over every depth map would.
"""

from __future__ import annotations

import numpy as np


def voxel_index(points: np.ndarray, voxel: float) -> np.ndarray:
    """(n,) index of each point's occupied voxel (0 .. m - 1) on the absolute grid."""
    cells = np.floor(points / voxel).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    if np.prod(span.astype(float)) < 2.0 ** 62:        # one int64 key per cell: a 1D unique, ~10x faster
        keys = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]
        _, inv = np.unique(keys, return_inverse=True)
    else:
        _, inv = np.unique(cells, axis=0, return_inverse=True)
    return inv.ravel()


def voxel_means(points: np.ndarray, voxel: float, values: np.ndarray | None = None,
                weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """(centroids (m, 3), mean values (m, c) or None, summed weights (m,)) of the occupied voxels."""
    if len(points) == 0:
        return points, values, np.zeros(0)
    inv = voxel_index(points, voxel)
    w = np.ones(len(points)) if weights is None else np.asarray(weights, float)
    total = np.bincount(inv, weights=w) if weights is not None else np.bincount(inv)

    def mean(a):
        return np.stack([np.bincount(inv, weights=a[:, k] * w if weights is not None else a[:, k]) / total
                         for k in range(a.shape[1])], axis=1)

    return mean(points), (None if values is None else mean(values)), np.asarray(total, float)


class VoxelFusion:
    """Points and colours added in chunks, fused on the absolute grid whenever `chunk` points are pending."""

    def __init__(self, voxel: float, chunk: int = 10_000_000):
        self.voxel, self.chunk = voxel, chunk
        self.points, self.colours, self.weights = np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        self.pending: list[tuple[np.ndarray, np.ndarray]] = []
        self.n_pending = 0

    def add(self, points: np.ndarray, colours: np.ndarray) -> None:
        self.pending.append((points, colours))
        self.n_pending += len(points)
        if self.n_pending >= self.chunk:
            self._fuse()

    def _fuse(self) -> None:
        if not self.pending:
            return
        pts = np.concatenate([self.points] + [p for p, _ in self.pending])
        cols = np.concatenate([self.colours] + [c for _, c in self.pending])
        w = np.concatenate([self.weights, np.ones(self.n_pending)])
        self.pending, self.n_pending = [], 0
        self.points, self.colours, self.weights = voxel_means(pts, self.voxel, cols, w)

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        self._fuse()
        return self.points, self.colours
