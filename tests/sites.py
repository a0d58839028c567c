"""Small site files written by the tests: CityJSON blocks (with and without ground surfaces, terrain,
transform, in a projected CRS) and meshes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh


def _building(verts: list, footprint: list[tuple[float, float]], base: float, height: float,
              ground: bool) -> tuple[list, list]:
    """A flat-roofed LoD2 block as a Solid shell: walls, roof (and ground surface); ring CCW seen from above."""
    n = len(footprint)
    start = len(verts)
    for x, y in footprint:
        verts.append([x, y, base])
    for x, y in footprint:
        verts.append([x, y, base + height])
    bottom = list(range(start, start + n))
    top = list(range(start + n, start + 2 * n))
    surfaces, values = [[top]], [1]
    if ground:
        surfaces.append([bottom[::-1]])
        values.append(2)
    for i in range(n):
        j = (i + 1) % n
        surfaces.append([[bottom[i], bottom[j], top[j], top[i]]])
        values.append(0)
    return surfaces, values


def write_cityjson(path: Path, blocks: list[dict], crs: str | None = "EPSG:2056", ground_surfaces: bool = True,
                   terrain: list | None = None, version: str = "1.1", scale: float = 0.001, origin=(0.0, 0.0)) -> Path:
    """blocks: [{"id", "footprint": [(x, y), ...], "base": z, "height": h}] in the CRS's metres (offset by origin)."""
    verts: list = []
    objects = {}
    for b in blocks:
        fp = [(x + origin[0], y + origin[1]) for x, y in b["footprint"]]
        surfaces, values = _building(verts, fp, b.get("base", 0.0), b["height"], ground_surfaces)
        sem = {"surfaces": [{"type": "WallSurface"}, {"type": "RoofSurface"}, {"type": "GroundSurface"}],
               "values": [values]}
        objects[b["id"]] = {"type": "Building", "geometry": [{"type": "Solid", "lod": "2", "boundaries": [surfaces],
                                                              "semantics": sem}]}
    if terrain is not None:
        start = len(verts)
        verts += [[x + origin[0], y + origin[1], z] for x, y, z in terrain["points"]]
        objects["terrain"] = {"type": "TINRelief", "geometry": [{"type": "CompositeSurface", "lod": "1",
                                                                 "boundaries": [[[start + i for i in t]]
                                                                                for t in terrain["triangles"]]}]}
    v = np.array(verts)
    translate = v.min(axis=0)
    doc = {"type": "CityJSON", "version": version, "CityObjects": objects,
           "transform": {"scale": [scale] * 3, "translate": translate.tolist()},
           "vertices": np.rint((v - translate) / scale).astype(np.int64).tolist()}
    if crs:
        doc["metadata"] = {"referenceSystem": f"https://www.opengis.net/def/crs/EPSG/0/{crs.split(':')[1]}"}
    Path(path).write_text(json.dumps(doc))
    return Path(path)


def rect(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def courtyard_blocks() -> list[dict]:
    """Row houses of different heights joined around a courtyard (a 40 x 40 m ring, 10 m deep)."""
    blocks = []
    heights = [9.0, 12.0, 27.0, 12.0, 10.5, 14.0, 9.5, 11.0, 13.0]
    sides = [rect(0, 0, 20, 10), rect(20, 0, 40, 10), rect(30, 10, 40, 15), rect(30, 15, 40, 25), rect(30, 25, 40, 40),
             rect(15, 30, 30, 40), rect(0, 30, 15, 40), rect(0, 20, 10, 30), rect(0, 10, 10, 20)]
    for k, (fp, h) in enumerate(zip(sides, heights)):
        blocks.append({"id": f"{{C9D4A5CF-094A-47DA-97E4-4A3BFD75D3A{k}}}", "footprint": fp, "height": h})
    return blocks


def lone_building_mm(path: Path) -> Path:
    """A 12 x 8 m building 27 m tall (walls and roof, no floor), written in millimetres."""
    box = trimesh.creation.box((12_000, 8_000, 27_000))
    box.apply_translation((0, 0, 13_500))
    keep = box.face_normals[:, 2] > -0.5                 # no floor: a city-model building has none
    box.update_faces(keep)
    box.export(path)
    return Path(path)


def city_grid(n: int = 5, pitch: float = 28.0, size: float = 16.0) -> list[dict]:
    """n x n flat-roofed blocks `size` m wide on a `pitch` m street grid, 8 to 30 m tall (seeded): a city where
    the buildings around a --bbox stand within a view's distance of its targets."""
    rng = np.random.default_rng(7)
    return [{"id": f"b-{i}-{j}", "footprint": rect(i * pitch, j * pitch, i * pitch + size, j * pitch + size),
             "height": float(rng.uniform(8.0, 30.0))} for i in range(n) for j in range(n)]
