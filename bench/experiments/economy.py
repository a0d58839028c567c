"""Image economy (issue 8.3): images of a plan against a coverage lower bound, for each built-in scene.

The bound is the surface to be covered divided by the new ground one image adds at the plan's
overlap: area / (footprint_w * footprint_h * (1 - forward) * (1 - side)), footprint at the plan's GSD.
Two ratios per scene (GSD 2 cm, 53% overlap, inter proxy, p4rtk_sim):

- polygon + line viewpoints against the bound of the polygon primitives' area (target <= 1.15x);
- all viewpoints (with the submodular point views) against the bound of the whole visible proxy
  surface (context: point primitives are small curved details that need views of their own).

Also the image counts of the oblique and nadir baselines at the same GSD (their F-scores need a
reconstruction: see `sgpg sweep` and the README's town table).

    python -m bench.experiments.economy
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from bench.common import image_new_area, polygon_line_ratio, write, yes
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.geometry.camera import get_camera
from sgpg.plan.planner import PlanConfig, plan
from sgpg.primitives.candidates import GeometryConfig

SCENES = ("mini", "zhlp", "town", "school", "campus")
GSD, OVERLAP = 0.02, 0.53
TARGET = 1.15


def main() -> None:
    cell = image_new_area(get_camera("p4rtk_sim"), GSD, OVERLAP)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in SCENES:
            scene = Path(tmp) / name
            write_scene(get_spec(name), scene)
            row = {"scene": name}
            for planner in ("sgpg", "oblique", "nadir"):
                r = plan(scene, PlanConfig(GeometryConfig(GSD, OVERLAP, OVERLAP), proxy="inter", planner=planner))
                row[f"{planner}_images"] = r.metrics["n_viewpoints"]
                row[f"{planner}_reconstructable"] = r.metrics["reconstructable_fraction"]
                if planner == "sgpg":
                    geo = r.geometry
                    by = r.plan["diagnostics"]["n_by_primitive"]
                    poly_area = sum(p.area for p in geo.primitives.polygons)
                    row.update({
                        "polygon_area_m2": poly_area, "visible_area_m2": float(geo.segmentation.mesh.area),
                        "polygon_line_views": by.get("polygon", 0) + by.get("line", 0), "point_views": by.get("point", 0),
                        "bound_polygons": poly_area / cell, "bound_visible": float(geo.segmentation.mesh.area) / cell})
                    row["ratio_polygon_line"] = polygon_line_ratio(r, cell)
                    row["ratio_polygon_only"] = by.get("polygon", 0) / row["bound_polygons"]
                    row["polygons"] = len(geo.primitives.polygons)
                    row["median_polygon_m2"] = float(np.median([p.area for p in geo.primitives.polygons]))
                    row["ratio_all"] = r.metrics["n_viewpoints"] / row["bound_visible"]
            rows.append(row)
            print(f"{name:7s} polygon+line {row['polygon_line_views']:5d} vs bound {row['bound_polygons']:7.1f} "
                  f"= {row['ratio_polygon_line']:.2f}x (polygons alone {row['ratio_polygon_only']:.2f}x, median polygon "
                  f"{row['median_polygon_m2']:.0f} m2); all {row['sgpg_images']:5d} vs {row['bound_visible']:7.1f} "
                  f"= {row['ratio_all']:.2f}x; oblique {row['oblique_images']}, nadir {row['nadir_images']}", flush=True)
    write("economy", {"gsd_m": GSD, "overlap": OVERLAP, "camera": "p4rtk_sim", "proxy": "inter",
                      "image_new_area_m2": cell, "rows": rows, "target_ratio_polygon_line": TARGET,
                      "met": {r["scene"]: r["ratio_polygon_line"] <= TARGET for r in rows}})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    e = load("economy")
    if e:
        for r in e["rows"]:
            out.append(("economy", f"{r['scene']}: polygon+line views / coverage bound", f"<= {e['target_ratio_polygon_line']}x",
                        f"{r['polygon_line_views']} / {r['bound_polygons']:.0f} = {r['ratio_polygon_line']:.2f}x "
                        f"(polygons alone {r['ratio_polygon_only']:.2f}x); all {r['sgpg_images']} vs oblique "
                        f"{r['oblique_images']}, nadir {r['nadir_images']}", yes(e["met"][r["scene"]])))
    return out


if __name__ == "__main__":
    main()
