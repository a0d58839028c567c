"""What every planner needs of a site: the proxy mesh, its ray caster, the safety surface (SDSM) and
the ground height. SGP-G builds its primitives on top (sgpg.primitives.candidates); the grid baselines use
this alone."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import trimesh

from sgpg.contract.records import CutArea, SceneRecord
from sgpg.geometry.raycast import Raycaster
from sgpg.site.proxy import load_proxy
from sgpg.site.sdsm import SDSM, SDSMConfig, build_sdsm

log = logging.getLogger(__name__)


@dataclass
class Site:
    mesh: trimesh.Trimesh          # the proxy, world ENU metres
    raycaster: Raycaster
    sdsm: SDSM
    ground_z: float
    seconds: dict = field(default_factory=dict)
    area: CutArea | None = None    # a site cut out of a larger model: targets only inside area.targets


def build_site(mesh: trimesh.Trimesh, sdsm_cfg: SDSMConfig, ground_z: float = 0.0, area: CutArea | None = None) -> Site:
    t0 = time.perf_counter()
    rc = Raycaster(mesh)
    sdsm = build_sdsm(mesh, sdsm_cfg, ground_z=ground_z, raycaster=rc)
    return Site(mesh, rc, sdsm, float(ground_z), {"sdsm_s": time.perf_counter() - t0}, area)


def load_scene_proxy(scene_dir: Path, proxy: str) -> tuple[trimesh.Trimesh, float]:
    """The proxy mesh of a scene folder and the scene's ground height."""
    scene = SceneRecord.from_folder(scene_dir)
    return load_proxy(scene.proxy_path(Path(scene_dir), proxy)), scene.ground_z
