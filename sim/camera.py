"""Rendering photographs at the plan camera's intrinsics with pybullet's EGL renderer.

The one place where OpenCV/COLMAP camera axes (x right, y down, z forward) meet OpenGL's (x right,
y up, looking down -z): `gl_view_matrix` flips y and z of cam_from_world, and `gl_projection`
maps pixel coordinates with centres at +0.5 (COLMAP) to normalised device coordinates. Both
matrices go to pybullet column-major.

Post-processing for realism (sim.params.Realism): exposure gain jitter, a per-image smooth
illumination gradient (uneven light, clouds), vignetting and Gaussian sensor noise, all seeded.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from sgpg.contract.files import redirect_fd
from sgpg.errors import InputError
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


TILE_PX = 4096            # frames wider or taller than this are rendered in tiles: pybullet hands each frame back
                          # as Python lists (an 8192 x 5460 frame peaked at 2.7 GB in one call), and GL's
                          # viewport limit (16,384 px on Mesa's llvmpipe) is never reached
FRAME_MEMORY_SHARE = 0.25  # a frame (the image, its float work copies) may take at most this share of the RAM


def check_frame_memory(camera: Camera) -> None:
    """Refuse a camera whose frames alone would take more than FRAME_MEMORY_SHARE of this machine's memory."""
    import os

    need = camera.width * camera.height * (3 + 3 * 4 + 4)      # the image, a float copy for the effects, depth
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if need > FRAME_MEMORY_SHARE * total:
        raise InputError(f"camera {camera.name}: a {camera.width} x {camera.height} frame needs about "
                         f"{need / 2**30:.1f} GB, more than {FRAME_MEMORY_SHARE:.0%} of this machine's "
                         f"{total / 2**30:.0f} GB")


def render(world, camera: Camera, cam_from_world: np.ndarray, near: float = 0.5, far: float = 300.0,
           depth: bool = False, tile_px: int = TILE_PX):
    """RGB (h, w, 3) uint8 image (and metric depth (h, w) float if asked) of the world; a frame larger than
    tile_px is rendered in tiles, each an off-centre pinhole of the same focal length."""
    if camera.width <= tile_px and camera.height <= tile_px:
        return _render_one(world, camera, cam_from_world, near, far, depth)
    rgb = np.zeros((camera.height, camera.width, 3), np.uint8)
    z = np.zeros((camera.height, camera.width), np.float32) if depth else None
    for y0 in range(0, camera.height, tile_px):
        for x0 in range(0, camera.width, tile_px):
            tw, th = min(tile_px, camera.width - x0), min(tile_px, camera.height - y0)
            # an off-centre frustum: its principal point may lie outside the tile, which Camera refuses
            tile = SimpleNamespace(width=tw, height=th, fx=camera.fx, fy=camera.fy, cx=camera.cx - x0, cy=camera.cy - y0)
            out = _render_one(world, tile, cam_from_world, near, far, depth)
            rgb[y0:y0 + th, x0:x0 + tw] = out[0] if depth else out
            if depth:
                z[y0:y0 + th, x0:x0 + tw] = out[1]
    return (rgb, z) if depth else rgb


def _render_one(world, camera: Camera, cam_from_world: np.ndarray, near: float, far: float, depth: bool):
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


EFFECT_ROWS = 256          # image effects are applied this many rows at a time (bounded temporaries, cache-sized)


def degrade(rgb: np.ndarray, realism: Realism, rng: np.random.Generator) -> np.ndarray:
    """Exposure jitter, uneven light, vignetting and sensor noise on an (h, w, 3) uint8 image.

    Worked in blocks of rows: the gain maps are built from a row and a column (they are sums of an x and a y
    term), and the sensor noise is drawn block by block, which draws the same numbers in the same order as one
    draw for the whole frame; so the photograph is the same at any block size (a test), at a fraction of the
    time and memory at 4864 x 3648."""
    if realism.exposure_jitter == 0 and realism.light_gradient == 0 and realism.vignetting == 0 \
            and realism.image_noise_sigma == 0:
        return rgb
    h, w = rgb.shape[:2]
    xn = ((np.arange(w, dtype=np.float32) - w / 2) / (w / 2))[None, :]
    gain = 1.0 + realism.exposure_jitter * rng.standard_normal()
    angle = rng.uniform(0, 2 * np.pi)
    c, s = np.cos(angle), np.sin(angle)
    out = np.empty_like(rgb)
    for y0 in range(0, h, EFFECT_ROWS):
        y1 = min(h, y0 + EFFECT_ROWS)
        yn = ((np.arange(y0, y1, dtype=np.float32) - h / 2) / (h / 2))[:, None]
        light = 1.0 + realism.light_gradient * (c * xn + s * yn) / np.sqrt(2)
        vignette = 1.0 - realism.vignetting * (xn ** 2 + yn ** 2) / 2
        img = np.multiply(rgb[y0:y1], (gain * light * vignette)[:, :, None], dtype=np.float64)
        noise = rng.standard_normal((y1 - y0, w, 3)).astype(np.float32)
        noise *= realism.image_noise_sigma
        img += noise
        out[y0:y1] = np.clip(np.rint(img, out=img), 0, 255, out=img)
    return out
