"""The geometry half of SGP-G planning: site (proxy, SDSM) -> segmentation, primitives, samples,
viewpoints.

`run_geometry` only wires the stage functions and times them; each stage lives in its own module.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import trimesh

from sgpg.constants import MAX_ALTITUDE_M, MIN_HEIGHT_M
from sgpg.errors import InputError
from sgpg.geometry.camera import Camera
from sgpg.geometry.raycast import Raycaster
from sgpg.options import opt
from sgpg.parsing import check_gsd_overlap, parse_overlap
from sgpg.primitives.extract import PrimitiveConfig, Primitives, extract_primitives
from sgpg.primitives.sampling import (
    Samples,
    SamplingConfig,
    drop_hidden,
    sample_primitives,
)
from sgpg.primitives.segment import Segmentation, SegmentConfig, segment
from sgpg.primitives.viewpoints import ViewpointConfig, Viewpoints, place_viewpoints
from sgpg.site.area import in_targets
from sgpg.site.build import Site, build_site
from sgpg.site.sdsm import SDSM, SDSMConfig

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GeometryConfig:
    gsd_m: float = opt(0.02, "ground sample distance on the surface, m/px", flag="gsd", metavar="M")
    forward: float = opt(0.53, "forward and side overlap: F, FORWARD-SIDE or FORWARD,SIDE, fractions or percent "
                         "(53, 0.53, 66-33, 60%)", flag="overlap", parse=parse_overlap, sets=("forward", "side"),
                         metavar="F")
    side: float = opt(0.53, "side overlap (set with --overlap)")
    sdsm: SDSMConfig = opt(factory=SDSMConfig, help="safety surface")
    segment: SegmentConfig = opt(factory=SegmentConfig, help="plane segmentation")
    primitives: PrimitiveConfig = opt(factory=PrimitiveConfig, help="primitive extraction")
    max_angle_deg: float = opt(60.0, "largest tilt of an adjusted view from the surface normal, deg")
    max_altitude_m: float = opt(MAX_ALTITUDE_M, "altitude limit above the ground, m", flag="max-altitude", metavar="M")
    min_height_m: float = opt(MIN_HEIGHT_M, "lowest viewpoint above the ground, m (views below it are tilted up the "
                              "cone or dropped; 0 reproduces the paper, which has no such limit)", flag="min-height",
                              metavar="M")

    def __post_init__(self):
        check_gsd_overlap(self.gsd_m, self.forward, self.side)
        if not 0.0 <= self.min_height_m < self.max_altitude_m:
            raise InputError(f"the minimum height ({self.min_height_m:g} m) must be at least 0 and below the altitude "
                             f"limit ({self.max_altitude_m:g} m)")

    def sampling(self) -> SamplingConfig:
        return SamplingConfig(self.gsd_m, self.forward, self.side)

    def viewpoints(self) -> ViewpointConfig:
        return ViewpointConfig(self.gsd_m, max_angle_deg=self.max_angle_deg, max_altitude_m=self.max_altitude_m,
                               min_height_m=self.min_height_m)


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
    n_outside_area: int = 0           # samples on obstacles outside a cut site's targets

    def counts(self) -> dict:
        vp = self.viewpoints
        return {"regions": self.segmentation.n_regions, **self.primitives.counts(),
                "targets": len(self.samples), "hidden_targets": self.n_hidden_samples,
                **({"obstacle_samples": self.n_outside_area} if self.n_outside_area else {}),
                "viewpoints": len(vp), "adjusted": int(vp.adjusted.sum()), "unplaceable": int(len(vp.unplaceable)),
                "below_min_height": int(len(vp.too_low)), "lost_to_min_height": int(len(vp.lost_to_height))}


def run_geometry(mesh: trimesh.Trimesh, camera: Camera, config: GeometryConfig, ground_z: float = 0.0,
                 progress=None, site: Site | None = None) -> Geometry:
    """Proxy -> SDSM (unless `site` has it), segmentation, primitives, targets, viewpoints."""
    steps = ["sdsm", "segment", "primitives", "sampling", "viewpoints"]
    t: dict = {}

    def tick(name, t0):
        t[f"{name}_s"] = time.perf_counter() - t0
        if progress:
            progress(len(t), len(steps), name)

    if site is None:
        site = build_site(mesh, config.sdsm, ground_z)
    t.update(site.seconds)
    if progress:
        progress(1, len(steps), "sdsm")
    t0 = time.perf_counter()
    seg = segment(site.mesh, config.segment, ground_z=site.ground_z)
    tick("segment", t0)
    t0 = time.perf_counter()
    prims = extract_primitives(seg, config.primitives)
    tick("primitives", t0)
    t0 = time.perf_counter()
    samples, n_hidden = drop_hidden(sample_primitives(prims, camera, config.sampling()), site.raycaster)
    n_outside = 0
    if site.area is not None:                     # obstacles around a cut site are flown around, not targets
        mine = in_targets(samples.position, site.area.targets)
        samples, n_outside = samples.subset(mine), int((~mine).sum())
    tick("sampling", t0)
    t0 = time.perf_counter()
    vps = place_viewpoints(samples, camera, site.sdsm, site.raycaster, config.viewpoints())
    tick("viewpoints", t0)
    geo = Geometry(site.mesh, site.raycaster, site.sdsm, seg, prims, samples, vps, n_hidden, t, n_outside)
    log.info("geometry: %s", geo.counts())
    return geo
