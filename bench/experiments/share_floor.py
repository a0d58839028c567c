"""How few views does the reconstructability model allow at 2 cm? Issue 15's planning targets against
the facades' sizes and against every way of cutting sgpg-share's views.

    python -m bench.experiments.share_floor [--scenes town,school]

Per scene at 2 cm / 53% (p4rtk_sim, the default proxy):
- the facades of sgpg-share (sgpg.planners.facades.facades): their areas against the coverage bound's cell (the
  new surface one image adds, bench/common.image_new_area), the bound itself, and the same bound
  when every facade costs at least one image, or at least two (a stereo pair: no facade is
  reconstructed from one image, and views of walls facing different ways cannot be shared);
- the paper's planner (`sgpg`), its reverse pass (`sgpg-global`: the views no sample needs dropped)
  and sgpg-share with its views cut every way it has (the stereo partners off or shared, an earlier
  stop of its selection, no bridges, the centred grid): views, polygon + line views against the
  bound, and the reconstructable fraction (H >= HT on uniform samples of the proxy, the planner's own
  judge).
Each row says whether it meets the issue's two planning targets: polygon + line at most 1.6x the
bound, and all views at most half of `sgpg`'s with a reconstructable fraction at most 0.5 pt below
`sgpg`'s. Writes bench/results/share_floor.json.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import image_new_area, planner_config, polygon_line_ratio, write, yes
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.geometry.camera import get_camera
from sgpg.plan.planner import plan
from sgpg.planners.facades import facades

GSD, OVERLAP = 0.02, 0.53
RATIO_TARGET, VIEWS_TARGET, RECON_SLACK = 1.6, 0.5, 0.005
CUTS = {  # planner, --set values under plan.planner
    "sgpg": ("sgpg", []),
    "sgpg-global": ("sgpg-global", []),
    "share": ("sgpg-share", []),
    "share lean": ("sgpg-share", ["share.shared_partners=true", "share.lam=0.3"]),
    "share lean lam 0.2": ("sgpg-share", ["share.shared_partners=true", "share.lam=0.2"]),
    "share lean lam 0.1": ("sgpg-share", ["share.shared_partners=true", "share.lam=0.1"]),
    "share no partners": ("sgpg-share", ["share.min_partners=0", "share.level_partners=0"]),
    "share no partners lam 0.3": ("sgpg-share", ["share.min_partners=0", "share.level_partners=0", "share.lam=0.3"]),
    "share no partners, no bridges": ("sgpg-share", ["share.min_partners=0", "share.level_partners=0",
                                                     "share.bridge=false"]),
    "share lean centred grid": ("sgpg-share", ["share.shared_partners=true", "share.lam=0.3", "share.grid=centred"]),
}


def facade_row(result, cfg, cell: float) -> dict:
    areas = np.array([f.outline.area for f in facades(list(result.geometry.primitives.polygons), cfg.share)])
    return {"facades": len(areas), "cell_m2": cell, "median_facade_m2": float(np.median(areas)),
            "facades_below_one_cell": int((areas < cell).sum()), "bound": float(areas.sum() / cell),
            "bound_one_per_facade": float(np.maximum(1.0, areas / cell).sum()),
            "bound_two_per_facade": float(np.maximum(2.0, areas / cell).sum())}


def scene_rows(folder: Path, cell: float) -> dict:
    rows, ref, bound = [], None, None
    for name, (planner, sets) in CUTS.items():
        cfg = planner_config(planner, GSD, sets)
        t0 = time.perf_counter()
        r = plan(folder, cfg)
        row = {"cut": name, "planner": planner, "set": sets, "views": r.metrics["n_viewpoints"],
               "by_kind": r.plan["diagnostics"]["n_by_primitive"], "ratio_polygon_line": polygon_line_ratio(r, cell),
               "reconstructable": r.metrics["reconstructable_fraction"], "planning_s": time.perf_counter() - t0}
        if ref is None:
            ref = row
        if bound is None and planner == "sgpg-share":
            bound = facade_row(r, cfg, cell)
        row["views_vs_sgpg"] = row["views"] / ref["views"]
        row["meets_ratio"] = row["ratio_polygon_line"] <= RATIO_TARGET
        row["meets_half"] = (row["views_vs_sgpg"] <= VIEWS_TARGET
                             and row["reconstructable"] >= ref["reconstructable"] - RECON_SLACK)
        rows.append(row)
        print({k: row[k] for k in ("cut", "views", "ratio_polygon_line", "reconstructable", "views_vs_sgpg")},
              flush=True)
    fair = [r for r in rows if r["reconstructable"] >= ref["reconstructable"] - RECON_SLACK]
    fewest = min(fair, key=lambda r: r["views"])
    return {"facades": bound, "rows": rows,
            "fewest_views_within_slack": {"cut": fewest["cut"], "views": fewest["views"],
                                          "views_vs_sgpg": fewest["views_vs_sgpg"]},
            "lowest_ratio_within_slack": min(r["ratio_polygon_line"] for r in fair)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="town,school")
    args = ap.parse_args()
    cell = image_new_area(get_camera("p4rtk_sim"), GSD, OVERLAP)
    out = {"gsd_m": GSD, "overlap": OVERLAP, "targets": {"ratio_polygon_line": RATIO_TARGET,
                                                          "views_vs_sgpg": VIEWS_TARGET, "recon_slack": RECON_SLACK}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenes.split(","):
            folder = Path(tmp) / name
            write_scene(get_spec(name), folder)
            out[name] = scene_rows(folder, cell)
    print(write("share_floor", out))


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    fl = load("share_floor")
    out = []
    for scene in ("town", "school"):
        d = (fl or {}).get(scene)
        if not d:
            continue
        f, few = d["facades"], d["fewest_views_within_slack"]
        ref = d["rows"][0]
        text = (f"{few['views']} views ({few['cut']}) = {few['views_vs_sgpg']:.2f}x sgpg's {ref['views']}; polygon + line at "
                f"best {d['lowest_ratio_within_slack']:.2f}x the bound; {f['facades_below_one_cell']} of {f['facades']} "
                f"facades smaller than one image's new surface (bound {f['bound']:.0f}, {f['bound_two_per_facade']:.0f} "
                f"at two images a facade)")
        out.append(("share", f"{scene} at 2 cm: fewest views within 0.5 pt of sgpg's reconstructable fraction, "
                    f"{len(d['rows']) - 1} other plans", "<= 0.5x sgpg; polygon + line <= 1.6x", text,
                    yes(few["views_vs_sgpg"] <= 0.5 and d["lowest_ratio_within_slack"] <= 1.6)))
    return out


if __name__ == "__main__":
    main()
