"""The geometry half of planning: proxy -> SDSM, segmentation, primitives, samples, viewpoints.

`run_geometry` only wires the stage functions and times them; each stage lives in its own module.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from sgpg.camera import Camera
from sgpg.errors import InputError
from sgpg.files import read_json
from sgpg.primitives import PrimitiveConfig, Primitives, extract_primitives
from sgpg.proxy import load_proxy
from sgpg.raycast import Raycaster
from sgpg.sampling import Samples, SamplingConfig, drop_hidden, sample_primitives
from sgpg.sdsm import SDSM, SDSMConfig, build_sdsm
from sgpg.segment import SegmentConfig, Segmentation, segment
from sgpg.viewpoints import ViewpointConfig, Viewpoints, place_viewpoints

log = logging.getLogger(__name__)

PROXIES = ("box", "coarse", "inter")


@dataclass(frozen=True)
class GeometryConfig:
    gsd_m: float
    forward: float = 0.53
    side: float = 0.53
    sdsm: SDSMConfig = SDSMConfig()
    segment: SegmentConfig = SegmentConfig()
    primitives: PrimitiveConfig = PrimitiveConfig()
    max_angle_deg: float = 60.0
    max_altitude_m: float = 120.0

    def sampling(self) -> SamplingConfig:
        return SamplingConfig(self.gsd_m, self.forward, self.side)

    def viewpoints(self) -> ViewpointConfig:
        return ViewpointConfig(self.gsd_m, max_angle_deg=self.max_angle_deg, max_altitude_m=self.max_altitude_m)


@dataclass
class Geometry:
    mesh: trimesh.Trimesh
    raycaster: Raycaster
    sdsm: SDSM
    segmentation: Segmentation
    primitives: Primitives
    samples: Samples
    viewpoints: Viewpoints
    n_hidden_samples: int
    seconds: dict = field(default_factory=dict)

    def counts(self) -> dict:
        vp = self.viewpoints
        return {"regions": self.segmentation.n_regions, **self.primitives.counts(),
                "targets": len(self.samples), "hidden_targets": self.n_hidden_samples,
                "viewpoints": len(vp), "adjusted": int(vp.adjusted.sum()), "unplaceable": int(len(vp.unplaceable))}


def scene_proxy_path(scene_dir: Path, proxy: str, meta: dict) -> Path:
    if proxy not in PROXIES:
        raise InputError(f"unknown proxy {proxy!r}; choose one of {', '.join(PROXIES)}")
    try:
        return Path(scene_dir) / meta["proxies"][proxy]["mesh"]
    except KeyError:
        raise InputError(f"scene {scene_dir} has no {proxy} proxy") from None


def run_geometry(mesh: trimesh.Trimesh, camera: Camera, config: GeometryConfig, ground_z: float = 0.0,
                 progress=None) -> Geometry:
    t = {}
    steps = ["sdsm", "segment", "primitives", "sampling", "viewpoints"]

    def tick(name, t0):
        t[f"{name}_s"] = time.perf_counter() - t0
        if progress:
            progress(len(t), len(steps), name)

    t0 = time.perf_counter()
    rc = Raycaster(mesh)
    sdsm = build_sdsm(mesh, config.sdsm, ground_z=ground_z, raycaster=rc)
    tick("sdsm", t0)
    t0 = time.perf_counter()
    seg = segment(mesh, config.segment, ground_z=ground_z)
    tick("segment", t0)
    t0 = time.perf_counter()
    prims = extract_primitives(seg, config.primitives)
    tick("primitives", t0)
    t0 = time.perf_counter()
    samples, n_hidden = drop_hidden(sample_primitives(prims, camera, config.sampling()), rc)
    tick("sampling", t0)
    t0 = time.perf_counter()
    vps = place_viewpoints(samples, camera, sdsm, rc, config.viewpoints())
    tick("viewpoints", t0)
    geo = Geometry(mesh, rc, sdsm, seg, prims, samples, vps, n_hidden, t)
    log.info("geometry: %s", geo.counts())
    return geo


def load_scene_proxy(scene_dir: Path, proxy: str) -> tuple[trimesh.Trimesh, float]:
    """The proxy mesh of a scene folder and the scene's ground height."""
    meta = read_json(Path(scene_dir) / "scene.json")
    mesh = load_proxy(scene_proxy_path(scene_dir, proxy, meta))
    return mesh, float(meta.get("ground_z", 0.0))


def region_colours(normals: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 colours of region normals as in the paper's Fig. 9, mapped (n + 1) / 2 * 255 so
    that negative components stay distinguishable."""
    return np.clip((normals * 0.5 + 0.5) * 255, 0, 255).astype(np.uint8)
