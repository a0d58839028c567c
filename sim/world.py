"""The simulated world: one pybullet client (DIRECT) with the ground-truth scene and EGL rendering.

Every pybullet call passes this world's `physicsClientId`. The scene's GT parts (one OBJ per
texture, docs/ARCHITECTURE.md) are loaded as static bodies with their textures (visual) and as concave
triangle meshes (collision).
"""

from __future__ import annotations

import importlib.util
import logging
from pathlib import Path

from sgpg.contract.files import redirect_fd
from sgpg.contract.records import SceneRecord
from sim.config import FlightConfig

log = logging.getLogger(__name__)


class SimError(RuntimeError):
    pass


class World:
    def __init__(self, scene_dir: Path, timestep: float = FlightConfig.timestep_s, egl: bool = True,
                 collision: bool = True, surroundings=None, flight_extent=None):
        """surroundings: a sim.surroundings.SurroundingsConfig (None: the world ends with the scene);
        flight_extent: (2, 2) xy min and max of everything the plan flies (the context keeps clear of it)."""
        with redirect_fd(2):          # pybullet prints its build time on import
            import pybullet as p

        self.p = p
        self.scene_dir = Path(scene_dir)
        self.scene = SceneRecord.from_folder(self.scene_dir)
        self.meta = self.scene.raw
        with redirect_fd(1):
            self.cid = p.connect(p.DIRECT)
        if self.cid < 0:
            raise SimError("cannot start a pybullet physics client")
        self.timestep = timestep
        p.setTimeStep(timestep, physicsClientId=self.cid)
        p.setGravity(0, 0, -9.80665, physicsClientId=self.cid)
        self.egl_plugin = -1
        if egl:
            self._load_egl()
        self.bodies = []
        self._tmp = None
        extra = self._surroundings(surroundings, flight_extent) if surroundings is not None else []
        for part in [*self.scene.part_paths(self.scene_dir), *extra]:
            path = str(part)
            vis = p.createVisualShape(p.GEOM_MESH, fileName=path, physicsClientId=self.cid)
            col = -1
            if collision:
                col = p.createCollisionShape(p.GEOM_MESH, fileName=path, flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                                             physicsClientId=self.cid)
            self.bodies.append(p.createMultiBody(0, col, vis, physicsClientId=self.cid))
        log.info("world: %d GT parts and %d of surroundings loaded, EGL %s", len(self.bodies) - len(extra), len(extra),
                 "on" if self.egl_plugin >= 0 else "off")

    def _surroundings(self, cfg, flight_extent) -> list[Path]:
        import tempfile

        import numpy as np

        from sim.surroundings import write_surroundings

        b = self.meta.get("bounds") or {}
        site = np.array([b.get("min", [0, 0, 0])[:2], b.get("max", [0, 0, 0])[:2]], float)
        extent = site if flight_extent is None else np.asarray(flight_extent, float)
        built_in = not self.meta.get("has_imported_gt") and self.meta.get("import_offset_m", [0, 0, 0]) == [0.0, 0.0, 0.0]
        self._tmp = tempfile.TemporaryDirectory(prefix="sgpg_surroundings_")
        return write_surroundings(Path(self._tmp.name), cfg, site, extent, float(self.meta.get("ground_z", 0.0)),
                                  built_in)

    def _load_egl(self) -> None:
        spec = importlib.util.find_spec("eglRenderer")
        if spec is None or spec.origin is None:
            raise SimError("pybullet's eglRenderer plugin is not installed; reinstall pybullet")
        with redirect_fd(1), redirect_fd(2):          # the plugin prints its EGL/GL banner
            self.egl_plugin = self.p.loadPlugin(spec.origin, "_eglRendererPlugin", physicsClientId=self.cid)
        if self.egl_plugin < 0:
            raise SimError("the EGL renderer could not load: install Mesa's EGL (apt-get install libegl1 "
                           "libgl1-mesa-dri) or run with a GPU driver")

    def ground_below(self, x: float, y: float, top_z: float, default: float) -> float:
        """The height (mm) of the first surface of the world straight below (x, y, top_z), or default when
        nothing is there."""
        hit = self.p.rayTest([x, y, top_z], [x, y, top_z - 2000.0], physicsClientId=self.cid)[0]
        return round(float(hit[3][2]), 3) if hit[0] >= 0 else default

    def step(self) -> None:
        self.p.stepSimulation(physicsClientId=self.cid)

    def close(self) -> None:
        if self.cid >= 0:
            if self.egl_plugin >= 0:
                with redirect_fd(1):
                    self.p.unloadPlugin(self.egl_plugin, physicsClientId=self.cid)
            self.p.disconnect(physicsClientId=self.cid)
            self.cid = -1
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
