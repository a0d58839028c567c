"""A site as read from the user's file, before it becomes a scene: surfaces in the file's own
coordinates (float64), each with its semantic class, plus what the reader learnt about the ground."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

# semantic classes of imported surfaces, and the procedural material each one is textured with
SEMANTICS = {"wall": "facade_plaster", "roof": "roof_tile", "roof_flat": "roof_flat", "ground": "paving",
             "terrain": "grass", "road": "asphalt", "water": "water", "vegetation": "foliage",
             "generic": "generic"}
TERRAIN_CLASSES = ("terrain", "road", "water")


@dataclass
class Part:
    vertices: np.ndarray          # (n, 3) float64, source coordinates
    faces: np.ndarray             # (m, 3) int
    semantic: str                 # a key of SEMANTICS
    obj: str = ""                 # the object it belongs to (CityJSON id, or mesh component)
    uv: np.ndarray | None = None  # (n, 2) texture coordinates, when the source has its own texture
    image: np.ndarray | None = None   # (h, w, 3) uint8 RGB texture of this part
    target: bool = True           # False: an obstacle near a --bbox cut, flown around but not planned for or scored
    kind: str = "structure"       # what it is part of: building, bridge, vegetation, other, ground, or structure
                                  # (a mesh file's surfaces); each proxy's deficit is reported per kind

    def mesh(self) -> trimesh.Trimesh:
        return trimesh.Trimesh(self.vertices, self.faces, process=False)


@dataclass
class Source:
    name: str
    parts: list[Part]
    crs: str | None = None                        # the CRS the file declares (or --crs gives)
    semantics: bool = False                       # surfaces carry semantics (CityJSON)
    notes: list[str] = field(default_factory=list)   # what the reader noticed (precision, skipped types)

    @property
    def has_terrain(self) -> bool:
        return any(p.semantic in TERRAIN_CLASSES for p in self.parts)

    def vertices(self) -> np.ndarray:
        return np.concatenate([p.vertices for p in self.parts]) if self.parts else np.zeros((0, 3))

    def objects(self) -> dict[str, list[Part]]:
        out: dict[str, list[Part]] = {}
        for p in self.parts:
            out.setdefault(p.obj, []).append(p)
        return out
