"""Sunlight baked into a chart's texels: each texel's surface point and normal from the chart's faces, one
shadow ray per texel toward the sun through the whole scene (open3d's ray casting), Lambert shading and the
sky's share (scenes.surfaces.light)."""

from __future__ import annotations

import cv2
import numpy as np
import open3d as o3d
import scipy.ndimage
import trimesh

from scenes.atlas import PAD
from scenes.surfaces import Sun, SurfaceProfile, light

SHIFT = 4                  # sub-texel bits of the rasteriser
PENUMBRA_RAD = 0.0093      # the sun's apparent diameter: a shadow's edge blurs by this much per metre of distance


class Sunlight:
    """Light of the procedural charts of a scene, every mesh of which (own-textured ones too) casts shadows."""

    def __init__(self, meshes: list[trimesh.Trimesh], sun: Sun, profile: SurfaceProfile):
        self.sun, self.profile = sun, profile
        self.scene = o3d.t.geometry.RaycastingScene()
        for m in meshes:
            if len(m.faces):
                self.scene.add_triangles(o3d.core.Tensor(np.asarray(m.vertices, np.float32)),
                                         o3d.core.Tensor(np.asarray(m.faces, np.uint32)))
        self.shadowed_share = [0, 0]          # texels the sun does not reach, texels lit

    def __call__(self, chart, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(h, w) float32 light of a chart's block whose texels sit at chart coordinates (u, v)."""
        face = _face_map(chart)
        tri = chart.vertices[chart.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        nf, q = n[face.ravel()], tri[face.ravel(), 0]
        b, c = (1, 2) if chart.axis == 0 else (0, 2) if chart.axis == 1 else (0, 1)
        a = chart.axis
        p = np.empty((face.size, 3))
        p[:, b], p[:, c] = u.ravel(), v.ravel()
        na = np.where(np.abs(nf[:, a]) < 1e-6, 1e-6, nf[:, a])
        p[:, a] = ((nf * q).sum(axis=1) - nf[:, b] * p[:, b] - nf[:, c] * p[:, c]) / na
        s = self.sun.direction
        # The sun's side of each texel, whatever the winding (an imported mesh may carry any): where that side is
        # a solid's inside, the shadow ray meets the solid's far side and the texel is dark, as it should be. The
        # sky's share (scenes.surfaces.light) does trust the winding.
        toward = np.where((nf @ s < 0)[:, None], -nf, nf)
        lift = max(0.02, chart.texel_m)           # off the surface, so that a texel does not shade itself
        origins = p + toward * lift
        rays = np.c_[origins, np.broadcast_to(s, origins.shape)].astype(np.float32)
        shadowed = self.scene.test_occlusions(o3d.core.Tensor(rays)).numpy().astype(bool)
        facing = (toward @ s > 1e-9) & ~shadowed      # texels the sun reaches
        self.shadowed_share[0] += int((~facing).sum())
        self.shadowed_share[1] += int(facing.size)
        lit = light(nf, ~facing, self.sun, self.profile, toward).reshape(face.shape)
        sigma = max(0.7, 2.0 * PENUMBRA_RAD / chart.texel_m)     # a shadow's edge about 2 m from its caster
        return cv2.GaussianBlur(lit, (0, 0), sigma)


def _face_map(chart) -> np.ndarray:
    """(h, w) index of the chart's face under each texel; texels outside every face take the nearest one's."""
    w, h = chart.size_px
    umin = chart.uv_m.min(axis=0)
    vmax = chart.uv_m[:, 1].max()
    px = np.c_[PAD + (chart.uv_m[:, 0] - umin[0]) / chart.texel_m, PAD + (vmax - chart.uv_m[:, 1]) / chart.texel_m]
    fixed = np.round(px * (1 << SHIFT)).astype(np.int32)
    face = np.full((h, w), -1, np.int32)
    for f, t in enumerate(chart.faces):
        cv2.fillConvexPoly(face, fixed[t], f, lineType=cv2.LINE_8, shift=SHIFT)
    empty = face < 0
    if empty.all():
        return np.zeros((h, w), np.int32)
    if empty.any():
        rows, cols = scipy.ndimage.distance_transform_edt(empty, return_distances=False, return_indices=True)
        face = face[rows, cols]
    return face
