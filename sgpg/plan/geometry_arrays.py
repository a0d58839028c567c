"""The planner's geometry as plain arrays, saved by the plan stage (RUN/planning/geometry.npz) so that
the plan's PNG, its own rerun recording and the run's recording draw it without planning again.

Everything is world ENU metres; colours are uint8 RGB.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np


def region_colours(normals: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 colours of region normals as in the paper's Fig. 9, mapped (n + 1) / 2 * 255 so
    that negative components stay distinguishable."""
    return np.clip((normals * 0.5 + 0.5) * 255, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class PlanPicture:
    seg_vertices: np.ndarray       # (v, 3) visible proxy faces' vertices
    seg_faces: np.ndarray          # (f, 3) int
    seg_colours: np.ndarray        # (f, 3) uint8, region normal colour per face
    lines: np.ndarray              # (l, 2, 3) line primitives' end points
    line_theta_deg: np.ndarray     # (l,) dihedral angle per line
    outline_points: np.ndarray     # (p, 3) polygon outlines, concatenated
    outline_sizes: np.ndarray      # (o,) int, points per outline
    point_primitives: np.ndarray   # (q, 3)
    targets: np.ndarray            # (t, 3)
    target_kind: np.ndarray        # (t,) int, sgpg.primitives.sampling kind
    candidates: np.ndarray         # (c, 3) candidate viewpoints (before selection)
    candidate_dirs: np.ndarray     # (c, 3) unit viewing directions
    candidate_kind: np.ndarray     # (c,) int
    unplaceable: np.ndarray        # (u, 3) targets with no clear viewpoint

    @staticmethod
    def from_geometry(geo) -> "PlanPicture":
        """From an sgpg.primitives.candidates.Geometry."""
        seg = geo.segmentation
        prims = geo.primitives
        outlines = []
        for p in prims.polygons:
            outlines.append(p.to_world(np.asarray(p.polygon.exterior.coords)) + p.normal * 0.02)
            outlines += [p.to_world(np.asarray(h.coords)) + p.normal * 0.02 for h in p.polygon.interiors]
        vp, s = geo.viewpoints, geo.samples
        return PlanPicture(
            np.asarray(seg.mesh.vertices), np.asarray(seg.mesh.faces), region_colours(seg.normals)[seg.labels],
            np.array([[l.p0, l.p1] for l in prims.lines]).reshape(-1, 2, 3),
            np.array([l.theta_deg for l in prims.lines], float),
            np.concatenate(outlines) if outlines else np.zeros((0, 3)),
            np.array([len(o) for o in outlines], np.int64),
            np.array([p.position for p in prims.points]).reshape(-1, 3),
            s.position, s.kind, vp.position, vp.directions, vp.kind, s.position[vp.unplaceable].reshape(-1, 3))

    @staticmethod
    def empty() -> "PlanPicture":
        z3, zi = np.zeros((0, 3)), np.zeros(0, np.int64)
        return PlanPicture(z3, np.zeros((0, 3), np.int64), np.zeros((0, 3), np.uint8), np.zeros((0, 2, 3)),
                           np.zeros(0), z3, zi, z3, z3, zi, z3, z3, zi, z3)

    def outlines(self) -> list[np.ndarray]:
        return np.split(self.outline_points, np.cumsum(self.outline_sizes)[:-1]) if len(self.outline_sizes) else []

    def save(self, path: Path) -> None:
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in fields(self)})

    @staticmethod
    def load(path: Path) -> "PlanPicture":
        with np.load(path) as z:
            return PlanPicture(**{f.name: z[f.name] for f in fields(PlanPicture)})
