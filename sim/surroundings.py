"""The world beyond the site, so that a view toward the horizon sees ground and town rather than the void.

The simulated world used to end where the scene's ground does (50 m from town's centre): 58-66% of the
below-horizon rays of the grids' views and 28-30% of SGP-G's saw nothing, and an oblique grid photographed
black. The flight's world now continues: a textured ground plane RADIUS_M around the site, 5 cm under
the scene's ground (hidden where the scene has its own), and for built-in scenes a band of context
buildings beyond everything the plan flies (seeded boxes of town heights; they are not in the proxies, so
they stand CLEAR_M outside the flight's extent). Only the flight sees them: the ground truth that scores the
model stays the site (eval.scoring crops the reconstruction to the scene's bounds).

Idealisations, said here: the surroundings are flat at the scene's ground height, their textures are seeded
noise like the site's, the context is boxes (no trees, no roofs).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import trimesh

from sgpg.options import opt

RADIUS_M = 3000.0              # the ground plane's half side around the site
TILE_M = 64.0                  # one repeat of the ground texture (1024 px: 6 cm a texel; large, so that the
                               # repetition does not give SfM false matches near the site)
CLEAR_M = 25.0                 # context buildings stand at least this far outside the flight's extent
BAND_M = 120.0                 # ... within a band this deep
SURROUNDINGS = ("none", "ground", "ground+context")


@dataclass(frozen=True)
class SurroundingsConfig:
    kind: str = opt("ground+context", "the world beyond the site the flight sees: none (the world ends with the "
                    "scene), ground (a textured plane to 3 km), ground+context (and boxes of town heights beyond "
                    "the flight, built-in scenes only)", choices=SURROUNDINGS, flag="surroundings")
    seed: int = opt(0, "seed of the context buildings and textures")

    def __post_init__(self):
        if self.kind not in SURROUNDINGS:
            from sgpg.errors import InputError

            raise InputError(f"unknown surroundings {self.kind!r}; choose one of {', '.join(SURROUNDINGS)}")


def ground_plane(centre_xy: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, uv, faces) of the square ground plane around the site, its texture repeating every TILE_M."""
    cx, cy = centre_xy
    r = RADIUS_M
    v = np.array([[cx - r, cy - r, z], [cx + r, cy - r, z], [cx + r, cy + r, z], [cx - r, cy + r, z]])
    return v, v[:, :2] / TILE_M, np.array([[0, 1, 2], [0, 2, 3]])


def context_boxes(extent: np.ndarray, z: float, rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """Boxes of 8-20 m side and 6-30 m height in a band around extent ((2, 2) xy min and max), none inside
    extent grown by CLEAR_M."""
    lo, hi = extent[0] - CLEAR_M, extent[1] + CLEAR_M
    out, spacing = [], 32.0
    xs = np.arange(lo[0] - BAND_M, hi[0] + BAND_M, spacing)
    ys = np.arange(lo[1] - BAND_M, hi[1] + BAND_M, spacing)
    for x in xs:
        for y in ys:
            w, d = rng.uniform(8, 20, 2)
            px, py = x + rng.uniform(0, spacing - w), y + rng.uniform(0, spacing - d)
            if px + w > lo[0] and px < hi[0] and py + d > lo[1] and py < hi[1]:
                continue                                   # the flight's area and its clearance stay free
            if rng.random() < 0.25:
                continue                                   # a street, a yard
            h = float(rng.choice([6.0, 9.0, 12.0, 15.0, 22.0, 30.0], p=[0.2, 0.3, 0.2, 0.15, 0.1, 0.05]))
            box = trimesh.creation.box((w, d, h))
            box.apply_translation([px + w / 2, py + d / 2, z + h / 2])
            out.append(box)
    return out


def _texture(rng: np.random.Generator, base: tuple[int, int, int], px: int = 1024) -> np.ndarray:
    """A seamless texture (its edges meet when it repeats): white noise low-passed at a few scales in the
    Fourier domain, where every filter is periodic."""
    f = np.fft.fftfreq(px)
    r2 = f[:, None] ** 2 + f[None, :] ** 2
    n = np.zeros((px, px))
    for sigma, w in ((24.0, 1.0), (6.0, 0.6), (1.5, 0.4)):
        spec = np.fft.fft2(rng.standard_normal((px, px))) * np.exp(-2.0 * np.pi ** 2 * sigma ** 2 * r2)
        band = np.fft.ifft2(spec).real
        n += w * band / max(float(band.std()), 1e-9)
    n /= max(float(np.abs(n).max()), 1e-6)
    img = np.clip(np.asarray(base, np.float32)[None, None, :] * (1.0 + 0.35 * n[..., None]), 0, 255)
    return img.astype(np.uint8)


def _write_obj(folder: Path, name: str, v: np.ndarray, uv: np.ndarray, f: np.ndarray, image: np.ndarray) -> Path:
    cv2.imwrite(str(folder / f"{name}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    (folder / f"{name}.mtl").write_text(f"newmtl {name}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd {name}.png\n")
    lines = [f"mtllib {name}.mtl", f"usemtl {name}"] + [f"v {a:.3f} {b:.3f} {c:.3f}" for a, b, c in v]
    lines += [f"vt {a:.5f} {b:.5f}" for a, b in uv] + [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in f + 1]
    (folder / f"{name}.obj").write_text("\n".join(lines) + "\n")
    return folder / f"{name}.obj"


def _box_uv(m: trimesh.Trimesh) -> np.ndarray:
    """Per-vertex texture coordinates of a box, the texture repeating every 6 m on its faces."""
    v = np.asarray(m.vertices)
    return np.c_[(v[:, 0] + v[:, 1]) / 6.0, v[:, 2] / 6.0]


def write_surroundings(folder: Path, cfg: SurroundingsConfig, site_bounds: np.ndarray, flight_extent: np.ndarray,
                       ground_z: float, built_in: bool) -> list[Path]:
    """OBJ files (with their textures) of the surroundings, written into folder; [] for kind none."""
    if cfg.kind == "none":
        return []
    rng = np.random.default_rng(cfg.seed)
    folder.mkdir(parents=True, exist_ok=True)
    centre = (site_bounds[0] + site_bounds[1]) / 2
    v, uv, f = ground_plane(centre, ground_z - 0.05)
    out = [_write_obj(folder, "surround_ground", v, uv, f, _texture(rng, (118, 112, 96)))]
    if cfg.kind == "ground+context" and built_in:
        extent = np.array([np.minimum(site_bounds[0], flight_extent[0]), np.maximum(site_bounds[1], flight_extent[1])])
        boxes = context_boxes(extent, ground_z, rng)
        if boxes:
            m = trimesh.util.concatenate(boxes)
            m.unmerge_vertices()
            out.append(_write_obj(folder, "surround_context", np.asarray(m.vertices), _box_uv(m), np.asarray(m.faces),
                                  _texture(rng, (150, 140, 128))))
    return out


def surroundings_mesh(paths: list[Path]) -> trimesh.Trimesh | None:
    """The surroundings as one mesh (for ray casts), or None."""
    meshes = [trimesh.load(p, force="mesh", process=False) for p in paths]
    return trimesh.util.concatenate(meshes) if meshes else None
