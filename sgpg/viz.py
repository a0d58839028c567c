"""Pictures of a plan: a rerun recording of the planner's geometry and a PNG top view.

rerun and matplotlib are imported here only, when a picture is asked for.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sgpg.geometry_stage import Geometry, region_colours
from sgpg.sampling import KIND_NAMES

KIND_COLOURS = {0: (40, 120, 255), 1: (255, 60, 60), 2: (255, 200, 0), 3: (0, 170, 90)}


def log_geometry(rr, geo: Geometry, prefix: str = "plan") -> None:
    """Log proxy segmentation, primitives, targets and viewpoints to the active rerun recording."""
    seg = geo.segmentation
    mesh = seg.mesh
    colours = region_colours(seg.normals)[seg.labels]
    rr.log(f"{prefix}/segmentation", rr.Mesh3D(vertex_positions=mesh.vertices[mesh.faces].reshape(-1, 3),
                                                triangle_indices=np.arange(3 * len(mesh.faces)).reshape(-1, 3),
                                                vertex_colors=np.repeat(colours, 3, axis=0)), static=True)
    prims = geo.primitives
    if prims.lines:
        rr.log(f"{prefix}/primitives/lines", rr.LineStrips3D([np.stack([l.p0, l.p1]) for l in prims.lines],
                                                             colors=[255, 255, 255], radii=0.08,
                                                             labels=[f"{l.theta_deg:.0f}" for l in prims.lines]),
               static=True)
    outlines = []
    for p in prims.polygons:
        ring = np.asarray(p.polygon.exterior.coords)
        outlines.append(p.to_world(ring) + p.normal * 0.02)
        outlines += [p.to_world(np.asarray(h.coords)) + p.normal * 0.02 for h in p.polygon.interiors]
    if outlines:
        rr.log(f"{prefix}/primitives/polygons", rr.LineStrips3D(outlines, colors=[0, 0, 0], radii=0.04), static=True)
    if prims.points:
        pts = np.array([p.position for p in prims.points])
        rr.log(f"{prefix}/primitives/points", rr.Points3D(pts, colors=[255, 200, 0], radii=0.15), static=True)
    s = geo.samples
    rr.log(f"{prefix}/targets", rr.Points3D(s.position, colors=[KIND_COLOURS[k] for k in s.kind], radii=0.12),
           static=True)
    vp = geo.viewpoints
    if len(vp):
        cols = np.array([KIND_COLOURS[k] for k in vp.kind])
        rr.log(f"{prefix}/viewpoints", rr.Points3D(vp.position, colors=cols, radii=0.25,
                                                    labels=[KIND_NAMES[k] for k in vp.kind]), static=True)
        rr.log(f"{prefix}/view_directions", rr.Arrows3D(origins=vp.position, vectors=vp.directions * 2.0,
                                                         colors=cols), static=True)
    if len(vp.unplaceable):
        rr.log(f"{prefix}/unplaceable_targets", rr.Points3D(s.position[vp.unplaceable], colors=[255, 0, 255],
                                                             radii=0.3), static=True)


def save_geometry_recording(path: Path, geo: Geometry) -> None:
    import rerun as rr

    rr.init("sgpg_plan", spawn=False)
    rr.save(str(path))
    rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    log_geometry(rr, geo)
    rr.disconnect()


def overview_png(path: Path, geo: Geometry, route: np.ndarray | None = None, title: str = "") -> None:
    """Top view: regions coloured by normal, lines, point primitives, viewpoints and (optionally) route."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    seg = geo.segmentation
    mesh = seg.mesh
    tri = mesh.vertices[mesh.faces]
    order = np.argsort(tri[:, :, 2].mean(axis=1))          # draw low faces first
    fig, ax = plt.subplots(figsize=(9, 9), dpi=110)
    ax.add_collection(PolyCollection(tri[order][:, :, :2], facecolors=region_colours(seg.normals)[seg.labels][order] / 255,
                                     edgecolors="none"))
    for l in geo.primitives.lines:
        ax.plot([l.p0[0], l.p1[0]], [l.p0[1], l.p1[1]], color="white", lw=0.8)
    if geo.primitives.points:
        pts = np.array([p.position for p in geo.primitives.points])
        ax.scatter(pts[:, 0], pts[:, 1], s=3, c="gold", label="point primitives")
    vp = geo.viewpoints
    if route is not None and len(route) > 1:
        ax.plot(route[:, 0], route[:, 1], color="black", lw=0.7, alpha=0.8, label="route")
    for k, name in KIND_NAMES.items():
        sel = vp.kind == k
        if sel.any():
            c = np.array(KIND_COLOURS[k]) / 255
            ax.scatter(vp.position[sel, 0], vp.position[sel, 1], s=8, color=c, label=f"{name} viewpoints ({sel.sum()})")
            d = vp.directions[sel]
            ax.quiver(vp.position[sel, 0], vp.position[sel, 1], d[:, 0], d[:, 1], color=c, scale=60, width=0.002)
    if len(vp.unplaceable):
        u = geo.samples.position[vp.unplaceable]
        ax.scatter(u[:, 0], u[:, 1], s=14, marker="x", c="magenta", label=f"unplaceable ({len(u)})")
    ax.set_aspect("equal")
    ax.autoscale()
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(title or "segmentation, primitives and viewpoints (top view)")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def save_plan_recording(path: Path, geo: Geometry, route_points: np.ndarray) -> None:
    """The geometry recording plus the planned route as a line strip."""
    import rerun as rr

    rr.init("sgpg_plan", spawn=False)
    rr.save(str(path))
    rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    log_geometry(rr, geo)
    rr.log("plan/route", rr.LineStrips3D([route_points], colors=[20, 20, 20], radii=0.1), static=True)
    rr.disconnect()
