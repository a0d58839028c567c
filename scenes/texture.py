"""Procedural, non-repeating textures that SIFT can find and match at 2-3 cm/px.

Every texel of an atlas comes from one seeded multi-octave value-noise field, so no two places of a
scene share a pattern (repetition breaks feature matching). Materials tint and structure that noise:
facades get windows, roofs get tile rows, a court gets a deliberately periodic pattern (the paper's
School has large repeated-texture ground areas). That is the `clean` surface profile; the others
(scenes.surfaces) flatten painted finishes and repeat windows module by module, as real sites do.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np


@dataclass(frozen=True)
class Material:
    color: tuple[int, int, int]      # base albedo, RGB 0..255
    texel_m: float                   # texture resolution on the surface, metres per texel
    contrast: float = 0.55           # amplitude of the luminance noise
    pattern: str = "noise"           # noise | facade | tiles | court | bark
    finish: str = "textured"         # textured | paint (plain walls, concrete, metal) | ground (asphalt, paving):
                                     # which contrast a surface profile scales (scenes.surfaces)


MATERIALS: dict[str, Material] = {
    "grass": Material((86, 118, 58), 0.03, 0.65),
    "asphalt": Material((92, 92, 98), 0.03, 0.60, finish="ground"),
    "paving": Material((158, 146, 128), 0.03, 0.55, finish="ground"),
    "court": Material((170, 92, 70), 0.04, 0.35, "court"),
    "facade_brick": Material((160, 96, 72), 0.03, 0.50, "facade"),
    "facade_plaster": Material((196, 186, 164), 0.03, 0.45, "facade", finish="paint"),
    "facade_concrete": Material((150, 150, 146), 0.03, 0.50, "facade", finish="paint"),
    "roof_flat": Material((118, 116, 110), 0.03, 0.60, finish="paint"),
    "roof_tile": Material((146, 70, 52), 0.03, 0.50, "tiles"),
    "roof_slate": Material((80, 84, 92), 0.03, 0.55, "tiles"),
    "metal": Material((170, 172, 176), 0.03, 0.45, finish="paint"),
    "concrete": Material((162, 158, 150), 0.03, 0.55, finish="paint"),
    "water": Material((52, 78, 96), 0.04, 0.45, finish="paint"),
    "bark": Material((92, 68, 48), 0.04, 0.55, "bark"),
    "foliage": Material((62, 102, 46), 0.04, 0.70),
    "generic": Material((150, 145, 135), 0.03, 0.60),
}

# Cheaper materials for planning-only scenes (campus): same looks, 5x coarser texels.
def coarse_material(name: str, factor: float = 5.0) -> Material:
    m = MATERIALS[name]
    return replace(m, texel_m=m.texel_m * factor)


def value_noise(rng: np.random.Generator, height: int, width: int,
                cells: tuple[int, ...] = (2, 4, 8, 16, 32, 96),
                weights: tuple[float, ...] = (0.9, 1.0, 0.9, 0.7, 0.5, 0.4)) -> np.ndarray:
    """(height, width) float32 multi-octave value noise, zero mean, roughly in [-1, 1]."""
    acc = np.zeros((height, width), np.float32)
    for c, w in zip(cells, weights):
        gh, gw = height // c + 2, width // c + 2
        small = rng.random((gh, gw), dtype=np.float32) - 0.5
        acc += w * cv2.resize(small, (gw * c, gh * c), interpolation=cv2.INTER_CUBIC)[:height, :width]
    acc /= max(float(np.abs(acc).max()), 1e-6)
    return acc


MODULE_M = (3.0, 3.2)      # a facade's window module, metres (along, up)


def module_tile(rng: np.random.Generator, texel_m: float) -> np.ndarray:
    """(rows, cols) noise of one facade module at texel_m: what repeats from window to window."""
    return value_noise(rng, int(np.ceil(MODULE_M[1] / texel_m)), int(np.ceil(MODULE_M[0] / texel_m)),
                       cells=(2, 4, 8, 16), weights=(0.9, 1.0, 0.9, 0.7))


def _in_module(tile: np.ndarray, texel_m: float, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    rows = np.rint(np.mod(v, MODULE_M[1]) / texel_m).astype(int) % tile.shape[0]     # rint: u and u + 3 m land
    cols = np.rint(np.mod(u, MODULE_M[0]) / texel_m).astype(int) % tile.shape[1]     # on the same texel
    return tile[rows, cols]


def paint(region: np.ndarray, noise: np.ndarray, material: Material, u: np.ndarray, v: np.ndarray,
          vertical: bool, profile=None, module: np.ndarray | None = None) -> None:
    """Paint one chart's pixel block in place.

    region: (h, w, 3) uint8 view of the atlas; noise: (h, w) float32 noise for those pixels;
    u, v: (h, w) chart coordinates in metres (v is up on walls); vertical: the chart is a wall;
    profile: a scenes.surfaces.SurfaceProfile (None: clean); module: module_tile() of this material, used by
    profiles whose windows repeat.
    """
    contrast = material.contrast
    if profile is not None:
        contrast *= {"paint": profile.paint_contrast, "ground": profile.ground_contrast}.get(material.finish, 1.0)
    repeats = profile is not None and profile.module_windows and module is not None
    lum = 1.0 + contrast * noise
    colour = np.asarray(material.color, np.float32)
    if material.pattern == "facade" and vertical:
        # Windows 1.3 x 1.5 m on a 3.0 x 3.2 m grid, each with its own shade from the noise.
        fu, fv = np.mod(u, 3.0), np.mod(v, 3.2)
        window = (fu > 0.85) & (fu < 2.15) & (fv > 0.9) & (fv < 2.4) & (v > 0.5)
        frame = (fu > 0.75) & (fu < 2.25) & (fv > 0.8) & (fv < 2.5) & (v > 0.5) & ~window
        if repeats:
            same = _in_module(module, material.texel_m, u, v)
            if profile.periodic_facades:
                lum = 1.0 + contrast * same
            lum = np.where(frame, 1.35 + 0.2 * same, lum)
            # glass: the sky's reflection, brighter toward the window's top, the same in every window
            up = np.clip((fv - 0.9) / 1.5, 0.0, 1.0)[..., None]
            sky = np.array([58, 70, 88], np.float32) * (1 - up) + np.array([150, 168, 186], np.float32) * up
            glass = sky * (1.0 + 0.04 * same[..., None])
            rgb = np.where(window[..., None], glass, colour * lum[..., None])
        else:
            lum = np.where(frame, 1.35 + 0.2 * noise, lum)
            glass = np.array([60, 74, 92], np.float32)
            rgb = np.where(window[..., None], glass * (0.8 + 0.6 * noise[..., None]), colour * lum[..., None])
    elif material.pattern == "tiles":
        rows = np.abs(np.mod(v if not vertical else v, 0.35) - 0.175) < 0.02
        lum = np.where(rows, 0.55 * lum, lum)
        rgb = colour * lum[..., None]
    elif material.pattern == "court":
        # A periodic 2 m checker with lines: repeated texture on purpose, faint noise on top.
        checker = (np.floor(u / 2.0) + np.floor(v / 2.0)) % 2 == 0
        lines = (np.mod(u, 8.0) < 0.08) | (np.mod(v, 8.0) < 0.08)
        base = np.where(checker, 1.15, 0.85) + 0.25 * noise
        rgb = np.where(lines[..., None], np.float32(235), colour * base[..., None])
    elif material.pattern == "bark":
        streaks = 0.25 * np.sin(u * 25.0 + 3.0 * noise)
        rgb = colour * (lum + streaks)[..., None]
    else:
        rgb = colour * lum[..., None]
    region[...] = np.clip(rgb, 0, 255).astype(np.uint8)
