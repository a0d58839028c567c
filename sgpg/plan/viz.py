"""Pictures of a plan: rerun entities of the planner's geometry and a PNG top view. Both draw a
`PlanPicture` (saved by the plan stage), never the planner itself.

rerun and matplotlib are imported here only, when a picture is asked for.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sgpg.plan.geometry_arrays import PlanPicture
from sgpg.primitives.sampling import KIND_NAMES

KIND_COLOURS = {0: (40, 120, 255), 1: (255, 60, 60), 2: (255, 200, 0), 3: (0, 170, 90)}


def log_picture(rec, pic: PlanPicture, prefix: str = "plan", views=None) -> None:
    """Log segmentation, primitives, targets and viewpoints to the rerun recording stream `rec`.

    views: (positions (n, 3), directions (n, 3), kinds (n,)) of the plan's final viewpoints; the
    candidates of the picture are drawn when it is None."""
    import rerun as rr

    if len(pic.seg_faces):
        tri = pic.seg_vertices[pic.seg_faces].reshape(-1, 3)
        rec.log(f"{prefix}/segmentation", rr.Mesh3D(vertex_positions=tri, triangle_indices=np.arange(len(tri)).reshape(-1, 3),
                                                    vertex_colors=np.repeat(pic.seg_colours, 3, axis=0)), static=True)
    if len(pic.lines):
        rec.log(f"{prefix}/primitives/lines", rr.LineStrips3D(list(pic.lines), colors=[255, 255, 255], radii=0.08,
                                                             labels=[f"{t:.0f}" for t in pic.line_theta_deg]), static=True)
    outlines = pic.outlines()
    if outlines:
        rec.log(f"{prefix}/primitives/polygons", rr.LineStrips3D(outlines, colors=[0, 0, 0], radii=0.04), static=True)
    if len(pic.point_primitives):
        rec.log(f"{prefix}/primitives/points", rr.Points3D(pic.point_primitives, colors=[255, 200, 0], radii=0.15),
               static=True)
    if len(pic.targets):
        rec.log(f"{prefix}/targets", rr.Points3D(pic.targets, colors=[KIND_COLOURS[k] for k in pic.target_kind],
                                                radii=0.12), static=True)
    pos, dirs, kinds = views if views is not None else (pic.candidates, pic.candidate_dirs, pic.candidate_kind)
    if len(pos):
        cols = np.array([KIND_COLOURS[int(k)] for k in kinds])
        rec.log(f"{prefix}/viewpoints", rr.Points3D(pos, colors=cols, radii=0.25, labels=[KIND_NAMES[int(k)] for k in kinds]),
               static=True)
        rec.log(f"{prefix}/view_directions", rr.Arrows3D(origins=pos, vectors=dirs * 2.0, colors=cols), static=True)
    if len(pic.unplaceable):
        rec.log(f"{prefix}/unplaceable_targets", rr.Points3D(pic.unplaceable, colors=[255, 0, 255], radii=0.3), static=True)


def save_plan_recording(path: Path, pic: PlanPicture, route_points: np.ndarray | None = None, views=None) -> None:
    """A recording of the planner's geometry (and the planned route as a line strip)."""
    import rerun as rr

    rec = rr.RecordingStream("sgpg_plan")
    rec.save(str(path))
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    log_picture(rec, pic, "plan", views)
    if route_points is not None and len(route_points) > 1:
        rec.log("plan/route", rr.LineStrips3D([route_points], colors=[20, 20, 20], radii=0.1), static=True)
    rec.flush()
    rec.disconnect()


def overview_png(path: Path, pic: PlanPicture, views=None, route: np.ndarray | None = None, title: str = "") -> None:
    """Top view: regions coloured by normal, lines, point primitives, viewpoints and (optionally) route."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    fig, ax = plt.subplots(figsize=(9, 9), dpi=110)
    if len(pic.seg_faces):
        tri = pic.seg_vertices[pic.seg_faces]
        order = np.argsort(tri[:, :, 2].mean(axis=1))          # draw low faces first
        ax.add_collection(PolyCollection(tri[order][:, :, :2], facecolors=pic.seg_colours[order] / 255, edgecolors="none"))
    for p0, p1 in pic.lines:
        ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color="white", lw=0.8)
    if len(pic.point_primitives):
        ax.scatter(pic.point_primitives[:, 0], pic.point_primitives[:, 1], s=3, c="gold", label="point primitives")
    if route is not None and len(route) > 1:
        ax.plot(route[:, 0], route[:, 1], color="black", lw=0.7, alpha=0.8, label="route")
    pos, dirs, kinds = views if views is not None else (pic.candidates, pic.candidate_dirs, pic.candidate_kind)
    for k, name in KIND_NAMES.items():
        sel = np.asarray(kinds) == k
        if sel.any():
            c = np.array(KIND_COLOURS[k]) / 255
            ax.scatter(pos[sel, 0], pos[sel, 1], s=8, color=c, label=f"{name} viewpoints ({sel.sum()})")
            ax.quiver(pos[sel, 0], pos[sel, 1], dirs[sel, 0], dirs[sel, 1], color=c, scale=60, width=0.002)
    if len(pic.unplaceable):
        u = pic.unplaceable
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
