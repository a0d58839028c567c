"""Rendering photographs at the plan camera's intrinsics with pybullet's EGL renderer.

The one place where OpenCV/COLMAP camera axes (x right, y down, z forward) meet OpenGL's (x right,
y up, looking down -z): `gl_view_matrix` flips y and z of cam_from_world, and `gl_projection`
maps pixel coordinates with centres at +0.5 (COLMAP) to normalised device coordinates. Both
matrices go to pybullet column-major.

Post-processing for realism (sim.params.Realism): exposure gain jitter, a per-image smooth
illumination gradient (uneven light, clouds), vignetting and Gaussian sensor noise, all seeded.
"""

from __future__ import annotations

import numpy as np

from sgpg.contract.files import redirect_fd
from sgpg.geometry.camera import Camera
from sim.params import Realism

GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])


def gl_view_matrix(cam_from_world: np.ndarray) -> np.ndarray:
    """(4, 4) OpenGL view matrix of a (3, 4) OpenCV cam_from_world."""
    M = np.eye(4)
    M[:3, :4] = cam_from_world
    return GL_FROM_CV @ M


def gl_projection(camera: Camera, near: float, far: float) -> np.ndarray:
    """(4, 4) OpenGL projection for pinhole intrinsics (COLMAP pixel convention)."""
    w, h = camera.width, camera.height
    return np.array([
        [2 * camera.fx / w, 0.0, 1.0 - 2 * camera.cx / w, 0.0],
        [0.0, 2 * camera.fy / h, 2 * camera.cy / h - 1.0, 0.0],
        [0.0, 0.0, -(far + near) / (far - near), -2 * far * near / (far - near)],
        [0.0, 0.0, -1.0, 0.0],
    ])


def _flat(M: np.ndarray) -> list[float]:
    return np.asarray(M, float).T.ravel().tolist()      # column-major, as pybullet wants


def render(world, camera: Camera, cam_from_world: np.ndarray, near: float = 0.5, far: float = 300.0,
           depth: bool = False):
    """RGB (h, w, 3) uint8 image (and metric depth (h, w) float if asked) of the world."""
    p = world.p
    args = (camera.width, camera.height, _flat(gl_view_matrix(cam_from_world)), _flat(gl_projection(camera, near, far)))
    kw = dict(renderer=p.ER_BULLET_HARDWARE_OPENGL, flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=world.cid)
    with redirect_fd(1):        # the EGL plugin prints its GL banner on stdout, in pieces over the first frames
        _, _, rgba, zbuf, _ = p.getCameraImage(*args, **kw)
    rgb = np.reshape(np.asarray(rgba, np.uint8), (camera.height, camera.width, 4))[:, :, :3].copy()
    if not depth:
        return rgb
    z = np.reshape(np.asarray(zbuf, np.float32), (camera.height, camera.width))
    return rgb, far * near / (far - (far - near) * z)


def degrade(rgb: np.ndarray, realism: Realism, rng: np.random.Generator) -> np.ndarray:
    """Exposure jitter, uneven light, vignetting and sensor noise on an (h, w, 3) uint8 image."""
    if realism.exposure_jitter == 0 and realism.light_gradient == 0 and realism.vignetting == 0 \
            and realism.image_noise_sigma == 0:
        return rgb
    h, w = rgb.shape[:2]
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    xn, yn = (x - w / 2) / (w / 2), (y - h / 2) / (h / 2)
    gain = 1.0 + realism.exposure_jitter * rng.standard_normal()
    angle = rng.uniform(0, 2 * np.pi)
    light = 1.0 + realism.light_gradient * (np.cos(angle) * xn + np.sin(angle) * yn) / np.sqrt(2)
    vignette = 1.0 - realism.vignetting * (xn ** 2 + yn ** 2) / 2
    img = rgb.astype(np.float32) * (gain * light * vignette)[:, :, None]
    img += realism.image_noise_sigma * rng.standard_normal(img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
