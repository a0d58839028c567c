"""The ground truth a model is scored against: the GT mesh (exact point-to-surface distances, open3d's
RaycastingScene), uniform samples of it (for recall), and a class for every face and sample.

Classes (by_class in metrics.json), from the geometry so that imported meshes get them too:
- ground: faces facing up (normal z >= 0.8) whose centre is within GROUND_BAND_M of the scene's ground height;
- wall: faces within 17 deg of vertical (|normal z| < 0.3);
- roof: the other faces facing up (normal z >= 0.3);
- other: faces facing down, and every face over a scene object that is not a building (trees, bridges:
  scene.json `objects` with a footprint), whatever its normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from shapely import contains_xy
from shapely.geometry import Polygon

CLASSES = ("ground", "wall", "roof", "other")
GROUND, WALL, ROOF, OTHER = range(4)
GROUND_BAND_M = 0.5


def face_classes(mesh: trimesh.Trimesh, ground_z: float, objects: list | None = None) -> np.ndarray:
    """(n_faces,) class index of every face (see the module text)."""
    nz = mesh.face_normals[:, 2]
    centre = mesh.triangles_center
    cls = np.full(len(nz), OTHER, np.int8)
    cls[np.abs(nz) < 0.3] = WALL
    cls[nz >= 0.3] = ROOF
    cls[(nz >= 0.8) & (np.abs(centre[:, 2] - ground_z) <= GROUND_BAND_M)] = GROUND
    for obj in objects or []:
        fp = obj.get("footprint")
        if obj.get("kind") == "building" or not fp or len(fp) < 3:
            continue
        inside = contains_xy(Polygon(fp), centre[:, 0], centre[:, 1]) & (centre[:, 2] > ground_z + GROUND_BAND_M)
        cls[inside] = OTHER
    return cls


@dataclass
class GroundTruth:
    mesh: trimesh.Trimesh
    samples: np.ndarray              # (n, 3) uniform samples of the surface
    sample_class: np.ndarray         # (n,) class index
    face_class: np.ndarray           # (n_faces,) class index
    _scene: object = None

    def closest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance to the surface, the nearest face's class) of each point (n, 3): exact, in float32 (local
        coordinates keep that within 0.1 mm over a few kilometres)."""
        import open3d as o3d

        pts = np.asarray(points, float).reshape(-1, 3)
        if not len(pts):
            return np.zeros(0), np.zeros(0, np.int8)
        if self._scene is None:
            self._scene = o3d.t.geometry.RaycastingScene()
            self._scene.add_triangles(o3d.core.Tensor(np.asarray(self.mesh.vertices, np.float32)),
                                      o3d.core.Tensor(np.asarray(self.mesh.faces, np.uint32)))
        ans = self._scene.compute_closest_points(o3d.core.Tensor(pts.astype(np.float32)))
        d = np.linalg.norm(ans["points"].numpy().astype(float) - pts, axis=1)
        return d, self.face_class[ans["primitive_ids"].numpy().astype(np.int64)]


def ground_truth(mesh: trimesh.Trimesh, density: float, max_points: int, seed: int, ground_z: float,
                 objects: list | None = None) -> GroundTruth:
    """The mesh sampled uniformly at `density` points per m^2 (capped at max_points), every sample classed."""
    import logging

    n_want = int(mesh.area * density)
    n = int(min(max_points, n_want))
    if n < n_want:
        logging.getLogger(__name__).warning("GT sampling capped at %d points (%.0f pts/m^2 instead of %.0f)", n,
                                            n / mesh.area, density)
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    fc = face_classes(mesh, ground_z, objects)
    return GroundTruth(mesh, np.asarray(pts), fc[face], fc)
