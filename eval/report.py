"""RUN/report.md and RUN/report.png: plan metrics, flight summary, reconstruction metrics, and a
figure with the top view of route and viewpoints and the GT points coloured by their distance to
the reconstruction."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def _load(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def figure(run: Path, out: Path, n_points: int = 150_000) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import trimesh
    from scipy.spatial import cKDTree

    from eval.metrics import evaluated_gt_mesh

    run = Path(run)
    plan = _load(run / "plan.json")
    meta = _load(run / "scene" / "scene.json")
    fig, axes = plt.subplots(1, 2, figsize=(15, 7.2), dpi=100)
    mesh = evaluated_gt_mesh(run / "scene", meta)
    pts, _ = trimesh.sample.sample_surface(mesh, n_points, seed=0)
    pts = np.asarray(pts)
    order = np.argsort(pts[:, 2])
    ax = axes[0]
    ax.scatter(pts[order, 0], pts[order, 1], c=pts[order, 2], s=0.3, cmap="Greys", alpha=0.5)
    if plan:
        from sgpg.export.waypoints import flight_sequence

        path = flight_sequence(plan["home"], plan["viewpoints"], plan["route"], plan["legs"])["points"]
        ax.plot(path[:, 0], path[:, 1], lw=0.6, color="tab:orange", label="route")
        P = np.array([v["position"] for v in plan["viewpoints"]])
        kinds = [v["primitive"] for v in plan["viewpoints"]]
        for kind, colour in (("polygon", "tab:blue"), ("line", "tab:red"), ("point", "gold"), ("grid", "tab:green")):
            sel = np.array([k == kind for k in kinds])
            if sel.any():
                ax.scatter(P[sel, 0], P[sel, 1], s=6, color=colour, label=f"{kind} ({sel.sum()})")
        ax.set_title(f"{plan['planner']} plan on {plan['proxy']}: {len(P)} viewpoints")
        ax.legend(loc="upper right", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax = axes[1]
    dense = run / "recon" / "dense.ply"
    if dense.is_file():
        import open3d as o3d

        rec = np.asarray(o3d.io.read_point_cloud(str(dense)).points)
        # capped at 0.5 m in the picture, so a bounded query is enough (an unbounded one is very slow
        # for GT points far from a dense cloud)
        d = cKDTree(rec).query(pts, distance_upper_bound=0.51, workers=2)[0] if len(rec) else np.full(len(pts), np.inf)
        sc = ax.scatter(pts[order, 0], pts[order, 1], c=np.minimum(d[order], 0.5), s=0.3, cmap="RdYlGn_r", vmin=0, vmax=0.5)
        fig.colorbar(sc, ax=ax, label="distance of GT points to the reconstruction (m, capped at 0.5)")
        ax.set_title("GT coverage by the reconstruction (top view)")
    else:
        ax.text(0.5, 0.5, "no reconstruction", ha="center", transform=ax.transAxes)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def _fmt(v, pct=False, digits=3):
    if v is None:
        return "-"
    return f"{100 * v:.1f}" if pct else f"{v:.{digits}f}"


def write_report(run: Path) -> Path:
    run = Path(run)
    plan = _load(run / "plan.json")
    flight = _load(run / "flight" / "summary.json")
    m = _load(run / "metrics.json")
    figure(run, run / "report.png")
    pm = plan.get("metrics", {})
    lines = [f"# Run report: {run.name}", "",
             f"Scene `{_load(run / 'scene' / 'scene.json').get('name', '?')}`, proxy `{plan.get('proxy')}`, planner "
             f"`{plan.get('planner')}`, GSD {plan.get('gsd_m')} m/px, overlap {plan.get('overlap')}.", "",
             "## Plan", "", "| viewpoints | length (m) | flight time (s) | energy (kJ) | planning (s) | reconstructable (%) |",
             "| --- | --- | --- | --- | --- | --- |",
             f"| {pm.get('n_viewpoints')} | {_fmt(pm.get('path_length_m'), digits=0)} | {_fmt(pm.get('flight_time_s'), digits=0)} | "
             f"{_fmt((pm.get('energy_j') or 0) / 1000, digits=1)} | {_fmt(pm.get('planning_time_s'), digits=1)} | "
             f"{_fmt(pm.get('reconstructable_fraction'), pct=True)} |", "",
             "## Flight", "", "| status | captures | time sim (s) | energy sim (kJ) | sim / Eq. 6 energy | tracking error mean / max (cm) | real-time factor | render fps |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |",
             f"| {flight.get('status')} | {flight.get('captures')}/{flight.get('planned')} | {_fmt(flight.get('flight_time_s'), digits=0)} | "
             f"{_fmt((flight.get('energy_j') or 0) / 1000, digits=1)} | {_fmt(flight.get('energy_ratio_sim_to_plan'), digits=2)} | "
             f"{_fmt((flight.get('mean_tracking_error_m') or 0) * 100, digits=1)} / {_fmt((flight.get('max_tracking_error_m') or 0) * 100, digits=1)} | "
             f"{_fmt(flight.get('real_time_factor'), digits=0)} | {_fmt(flight.get('render_fps'), digits=1)} |", "",
             "## Reconstruction", "", f"Status: **{m.get('status')}**. Registered {m.get('n_registered')}/{m.get('n_images')} images, "
             f"reprojection error {_fmt(m.get('reprojection_error_px'))} px, mean GSD {_fmt((m.get('mean_gsd_m') or 0) * 100, digits=2)} cm.", "",
             "| threshold (m) | precision (%) | recall (%) | F-score (%) |", "| --- | --- | --- | --- |"]
    for d in (m.get("precision") or {}):
        lines.append(f"| {d} | {_fmt(m['precision'][d], True)} | {_fmt(m['recall'][d], True)} | {_fmt(m['fscore'][d], True)} |")
    lines += ["", f"90% distances: precision {_fmt(m.get('precision_90_m'))} m, recall {_fmt(m.get('recall_90_m'))} m.", "",
              "![route, viewpoints and GT coverage](report.png)", ""]
    out = run / "report.md"
    out.write_text("\n".join(lines))
    return out
