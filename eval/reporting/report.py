"""RUN/report.md and RUN/report.png: plan metrics, flight summary, reconstruction metrics, and a
figure with the top view of route and viewpoints and the GT points coloured by their distance to
the reconstruction. Everything is read: the plan's flight polyline, the flight's summary, and the
metrics and distances evaluation computed."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from eval.scoring.evaluate import Distances
from eval.scoring.metrics import FIGURE_CAP_M
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import MetricsRecord, PlanRecord, read_plan_timings
from sgpg.contract.summaries import FlightSummary
from sgpg.route.flightpath import FlightPath

KIND_COLOURS = (("polygon", "tab:blue"), ("line", "tab:red"), ("point", "gold"), ("grid", "tab:green"))


def _load(path: Path) -> dict:
    try:
        return json.loads(path.read_text()) if path.is_file() else {}
    except json.JSONDecodeError:
        return {}


def _flight_path(paths: RunPaths, plan: PlanRecord) -> FlightPath:
    return FlightPath.load(paths.flight_polyline) if paths.flight_polyline.is_file() else FlightPath.from_plan(plan)


def _plan_panel(ax, plan: PlanRecord, path: FlightPath, dist: Distances) -> None:
    pts = dist.gt_points
    order = np.argsort(pts[:, 2])
    ax.scatter(pts[order, 0], pts[order, 1], c=pts[order, 2], s=0.3, cmap="Greys", alpha=0.5)
    ax.plot(path.points[:, 0], path.points[:, 1], lw=0.6, color="tab:orange", label="route")
    P = np.array([v.position for v in plan.viewpoints]).reshape(-1, 3)
    kinds = np.array([v.primitive for v in plan.viewpoints])
    for kind, colour in KIND_COLOURS:
        sel = kinds == kind
        if sel.any():
            ax.scatter(P[sel, 0], P[sel, 1], s=6, color=colour, label=f"{kind} ({sel.sum()})")
    ax.set_title(f"{plan.planner} plan on {plan.proxy}: {len(P)} viewpoints")
    ax.legend(loc="upper right", fontsize=7)


def figure(paths: RunPaths, plan: PlanRecord, dist: Distances, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(15, 7.2), dpi=100)
    _plan_panel(axes[0], plan, _flight_path(paths, plan), dist)
    ax = axes[1]
    pts = dist.gt_points
    order = np.argsort(pts[:, 2])
    if np.isfinite(dist.gt_to_recon).any():
        d = np.minimum(dist.gt_to_recon[order], FIGURE_CAP_M)
        sc = ax.scatter(pts[order, 0], pts[order, 1], c=d, s=0.3, cmap="RdYlGn_r", vmin=0, vmax=FIGURE_CAP_M)
        fig.colorbar(sc, ax=ax, label=f"distance of GT points to the reconstruction (m, capped at {FIGURE_CAP_M})")
        ax.set_title("GT coverage by the reconstruction (top view)")
    else:
        ax.text(0.5, 0.5, "no reconstruction", ha="center", transform=ax.transAxes)
    for a in axes:
        a.set_aspect("equal")
        a.set_xlabel("east (m)")
    axes[0].set_ylabel("north (m)")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def _fmt(v, pct=False, digits=3):
    if v is None:
        return "-"
    return f"{100 * v:.1f}" if pct else f"{v:.{digits}f}"


def _table(head: list[str], row: list) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head), "| " + " | ".join(str(v) for v in row) + " |", ""]


def markdown(paths: RunPaths, plan: PlanRecord, m: MetricsRecord) -> str:
    flight = asdict(FlightSummary.read(paths.flight_summary)) if paths.flight_summary.is_file() else {}
    pm, scene = plan.metrics, _load(paths.scene_json)
    lines = [f"# Run report: {paths.root.name}", "",
             f"Scene `{scene.get('name', '?')}`, proxy `{plan.proxy}`, planner `{plan.planner}`, GSD {plan.gsd_m} m/px, "
             f"overlap {plan.overlap[0]:g}/{plan.overlap[1]:g}.", "", "## Plan", ""]
    lines += _table(["viewpoints", "length (m)", "flight time (s)", "energy (kJ)", "planning (s)", "reconstructable (%)"],
                    [pm.get("n_viewpoints"), _fmt(pm.get("path_length_m"), digits=0), _fmt(pm.get("flight_time_s"), digits=0),
                     _fmt((pm.get("energy_j") or 0) / 1000, digits=1), _fmt(read_plan_timings(paths).get("planning_time_s"), digits=1),
                     _fmt(pm.get("reconstructable_fraction"), pct=True)])
    lines += ["## Flight", ""]
    lines += _table(["status", "captures", "time sim (s)", "energy sim (kJ)", "sim / Eq. 6 energy",
                     "tracking error mean / max (cm)", "real-time factor", "render fps"],
                    [flight.get("status"), f"{flight.get('captures')}/{flight.get('planned')}",
                     _fmt(flight.get("flight_time_s"), digits=0), _fmt((flight.get("energy_j") or 0) / 1000, digits=1),
                     _fmt(flight.get("energy_ratio_sim_to_plan"), digits=2),
                     f"{_fmt((flight.get('mean_tracking_error_m') or 0) * 100, digits=1)} / "
                     f"{_fmt((flight.get('max_tracking_error_m') or 0) * 100, digits=1)}",
                     _fmt(flight.get("real_time_factor"), digits=0), _fmt(flight.get("render_fps"), digits=1)])
    e = m.extra
    lines += ["## Reconstruction", "", f"Status: **{m.status}**. Registered {m.n_registered}/{m.n_images} images, "
              f"reprojection error {_fmt(e.get('reprojection_error_px'))} px, mean GSD "
              f"{_fmt((e.get('mean_gsd_m') or 0) * 100, digits=2)} cm.", "",
              "| threshold (m) | precision (%) | recall (%) | F-score (%) |", "| --- | --- | --- | --- |"]
    for d in m.precision:
        lines.append(f"| {d} | {_fmt(m.precision[d], True)} | {_fmt(m.recall[d], True)} | {_fmt(m.fscore[d], True)} |")
    lines += ["", f"90% distances: precision {_fmt(m.precision_90_m)} m, recall {_fmt(m.recall_90_m)} m.", ""]
    lines += _stereo_scale(e.get("stereo_gsd_m"), e.get("stereo_scale"), list(m.precision))
    lines += _calibration(e.get("calibration"))
    lines += _ground_control(e.get("ground_control"))
    lines += _class_table(m.extra)
    lines += [
              "![route, viewpoints and GT coverage](report.png)", ""]
    return "\n".join(lines)


def _stereo_scale(stereo_gsd_m: float | None, scale: float | None, thresholds: list[str]) -> list[str]:
    """What the size dense stereo ran at does to the scores: thresholds under two stereo pixels measure it."""
    if not stereo_gsd_m or not scale:
        return []
    limited = [t for t in thresholds if float(t) < 2.0 * stereo_gsd_m]
    said = f"Dense stereo ran at {'full size' if scale == 1 else f'1/{round(1 / scale)} size'}: a stereo pixel is " \
           f"{100 * stereo_gsd_m:.1f} cm on the model"
    if not limited:
        return [said + ".", ""]
    what = "the photographs' GSD" if scale == 1 else "that size (`reconstruct.dense.max_image_px` sets it)"
    return [said + f"; the scores at {', '.join(limited)} m (under two stereo pixels) measure {what} more than the "
            "plan.", ""]


def _calibration(c: dict | None) -> list[str]:
    """The camera SfM solved for, against the photographs' true lens."""
    if not c or "focal_error_pct" not in c:
        return [f"Camera: `{c['model']}` against {c['truth']}.", ""] if c else []
    return [f"Camera: `{c['model']}` against the true lens `{c['truth']}`: focal length {c['focal_error_pct']:+.2f}%, "
            f"principal point {c['principal_point_error_px']:.1f} px off; a pixel's ray lands "
            f"{c['reprojection_rms_px']:.2f} px (RMS), at most {c['reprojection_max_px']:.2f} px, from where the lens "
            f"puts it" + (f"; {c['unrotated_rms_px']:.2f} px (RMS) after the rotation that best removes it (what the "
                          "poses cannot absorb)" if "unrotated_rms_px" in c else "") + ".", ""]


def _ground_control(g: dict | None) -> list[str]:
    """What the ground control points did to the model."""
    if not g:
        return []
    if not g.get("applied"):
        return [f"Ground control: {g['triangulated']} of {g['targets']} targets triangulated from {g['marks']} marks, "
                "too few: the model stays aligned to the camera positions.", ""]
    a, t = g["residual_after"], g["to_true_after"]
    return [f"Ground control: {g['triangulated']} of {g['targets']} targets from {g['marks']} marks moved the model by "
            f"{', '.join(f'{100 * v:+.1f}' for v in g['shift_m'])} cm (east, north, up); residual at the surveyed "
            f"targets {100 * a['xy_m']:.1f} cm horizontal, {100 * a['z_m']:.1f} cm vertical (RMS); at their true "
            f"positions {100 * t['xy_m']:.1f} / {100 * t['z_m']:.1f} cm.", ""]


def _class_table(extra: dict) -> list[str]:
    """F at each threshold per surface class and without the ground (precision from exact distances)."""
    by = extra.get("by_class") or {}
    if not by:
        return []
    cols = [(c, by[c]) for c in by] + [("buildings (no ground)", extra.get("without_ground") or {})]
    lines = ["F-score (%) by surface class (GT samples of each: " +
             ", ".join(f"{c} {v.get('n_gt_points', 0):,}" for c, v in cols[:-1]) + "):", "",
             "| threshold (m) | " + " | ".join(c for c, _ in cols) + " |", "|" + " --- |" * (len(cols) + 1)]
    for d in (extra.get("by_class", {}).get("wall", {}).get("fscore") or {}):
        lines.append(f"| {d} | " + " | ".join(_fmt((v.get("fscore") or {}).get(d), True) for _, v in cols) + " |")
    return lines + [""]


def write_report(paths: RunPaths, metrics: MetricsRecord, dist: Distances, out: RunPaths) -> None:
    """report.md and report.png of the run at `paths`, written under `out`."""
    plan = PlanRecord.from_json(paths.plan_json)
    figure(paths, plan, dist, out.report_png)
    out.report_md.write_text(markdown(paths, plan, metrics))
