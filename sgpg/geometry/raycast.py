"""Batched ray casting against a triangle mesh (open3d's Embree-backed RaycastingScene).

One object per mesh; it holds the scene and the face normals. All queries are vectorised over rays.
"""

from __future__ import annotations

import numpy as np
import trimesh


class Raycaster:
    """Ray queries on `mesh`. Arrays are world ENU metres."""

    def __init__(self, mesh: trimesh.Trimesh):
        import open3d as o3d

        self._o3d = o3d
        self.mesh = mesh
        self.face_normals = np.asarray(mesh.face_normals)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(np.ascontiguousarray(mesh.vertices, np.float32)),
                                 o3d.core.Tensor(np.ascontiguousarray(mesh.faces, np.uint32)))

    def cast(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hit of each ray. origins, dirs: (n, 3) float (dirs unit length).

        Returns t (n,) float, the distance to the hit (inf for none), and face (n,) int (-1 for none).
        """
        rays = np.concatenate([origins, dirs], axis=1).astype(np.float32)
        if len(rays) == 0:
            return np.zeros(0), np.zeros(0, np.int64)
        out = self.scene.cast_rays(self._o3d.core.Tensor(rays))
        t = out["t_hit"].numpy().astype(float)
        face = out["primitive_ids"].numpy().astype(np.int64)
        face[~np.isfinite(t)] = -1
        return t, face

    def distance(self, points: np.ndarray, chunk: int = 1_000_000) -> np.ndarray:
        """(n,) float: the distance of each point (n, 3) to the nearest point of the mesh (unsigned)."""
        points = np.asarray(points, np.float32).reshape(-1, 3)
        out = np.empty(len(points))
        for s in range(0, len(points), chunk):
            q = self._o3d.core.Tensor(np.ascontiguousarray(points[s:s + chunk]))
            out[s:s + chunk] = self.scene.compute_distance(q).numpy()
        return out

    def segments_clear(self, a: np.ndarray, b: np.ndarray, skip_start: float = 0.0,
                       skip_end: float = 0.0) -> np.ndarray:
        """(n,) bool: True where the segment a->b crosses no face of the mesh.

        a, b: (n, 3) float. The first `skip_start` and last `skip_end` metres are ignored (a sight
        line starts on the surface it looks at).
        """
        d = b - a
        length = np.linalg.norm(d, axis=1)
        dirs = d / np.maximum(length, 1e-12)[:, None]
        start = a + dirs * skip_start
        t, _ = self.cast(start, dirs)
        return t >= (length - skip_start - skip_end)

    def heights(self, x: np.ndarray, y: np.ndarray, z_top: float | None = None) -> np.ndarray:
        """Highest surface z under each (x, y) by casting down from above the mesh (NaN: no surface)."""
        top = float(self.mesh.bounds[1, 2] + 1.0) if z_top is None else z_top
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        origins = np.stack([x.ravel(), y.ravel(), np.full(x.size, top)], axis=1)
        dirs = np.tile([0.0, 0.0, -1.0], (x.size, 1))
        t, _ = self.cast(origins, dirs)
        return np.where(np.isfinite(t), top - t, np.nan).reshape(x.shape)

    def inside_solid(self, points: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(n,) bool: the point is enclosed, judged by whether the ray along `dirs` first meets a back face.

        A ray leaving a closed solid from inside meets the inner side of a face (whose normal points
        along the ray); from outside it meets a front face or nothing.
        """
        t, face = self.cast(points, dirs)
        hit = face >= 0
        out = np.zeros(len(points), bool)
        out[hit] = np.einsum("ij,ij->i", self.face_normals[face[hit]], dirs[hit]) > 0
        return out
