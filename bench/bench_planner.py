"""Planner benchmark (issue 4): full planning of built-in scenes per proxy, the oblique baseline,
and the heuristic's throughput.

Prints and writes bench/results/planner.json: per scene and proxy the viewpoints, path length,
flight time, energy, planning time (with a per-stage breakdown) and reconstructable fraction.
Targets: town (inter proxy, p4rtk_sim, GSD 2 cm) planned in under 30 s on 2 cores.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import write  # noqa: E402

from scenes.build import write_scene  # noqa: E402
from scenes.catalog import get_spec  # noqa: E402
from sgpg.camera import get_camera  # noqa: E402
from sgpg.geometry_stage import GeometryConfig  # noqa: E402
from sgpg.heuristic import HeuristicConfig, h_values, visibility  # noqa: E402
from sgpg.planner import PlanConfig, cam_rotations, plan  # noqa: E402

SCENES = ("zhlp", "town", "school")
PROXIES = ("box", "coarse", "inter")


def heuristic_throughput(result) -> dict:
    """Sample-view pairs per second for visibility (with and without occlusion) and H."""
    cam = get_camera("p4rtk_sim")
    geo, vp = result.geometry, result.viewpoints
    s = geo.samples
    d = cam.distance_for_gsd(0.02)
    cfg = HeuristicConfig()
    R = cam_rotations(vp)
    out = {}
    for occl in (False, True):
        t0 = time.perf_counter()
        table = visibility(s.position, s.normal, vp.position, R, cam, 2 * d, cfg, geo.raycaster if occl else None)
        t_vis = time.perf_counter() - t0
        t0 = time.perf_counter()
        h_values(table, 2 * d, cfg)
        t_h = time.perf_counter() - t0
        k = table.counts()
        pairs = float((k * (k - 1) / 2).sum())
        out["occlusion" if occl else "no_occlusion"] = {
            "samples": len(s), "views": len(vp), "visible_sample_view": int(k.sum()),
            "visibility_s": t_vis, "sample_view_candidates_per_s": len(s) * min(len(vp), 3 * cfg.max_views_per_sample) / t_vis,
            "h_s": t_h, "view_pairs": pairs, "view_pairs_per_s": pairs / max(t_h, 1e-9)}
    return out


def main() -> None:
    rows, stages, throughput = [], {}, None
    with tempfile.TemporaryDirectory() as tmp:
        for name in SCENES:
            scene = Path(tmp) / name
            write_scene(get_spec(name), scene)
            for planner, proxies in (("sgpg", PROXIES), ("oblique", ("coarse",))):
                for proxy in proxies:
                    cfg = PlanConfig(GeometryConfig(0.02), proxy=proxy, planner=planner)
                    r = plan(scene, cfg)
                    m = r.metrics
                    rows.append({"scene": name, "proxy": proxy, "planner": planner, **m,
                                 "route_energy_aco_j": r.plan["diagnostics"]["route"]["energy_j"],
                                 "route_energy_ortools_j": r.plan["diagnostics"].get("route_compare", {}).get("energy_j")})
                    stages[f"{name}/{proxy}/{planner}"] = r.plan["diagnostics"]["stage_seconds"]
                    print(f"{name:7s} {proxy:7s} {planner:8s} {m['n_viewpoints']:5d} vp {m['path_length_m']:7.0f} m "
                          f"{m['flight_time_s']:6.0f} s {m['energy_j'] / 1e3:7.1f} kJ plan {m['planning_time_s']:5.1f} s "
                          f"recon {100 * m['reconstructable_fraction']:5.1f}%", flush=True)
                    if name == "town" and proxy == "inter" and planner == "sgpg":
                        throughput = heuristic_throughput(r)
    town = next(r for r in rows if r["scene"] == "town" and r["proxy"] == "inter" and r["planner"] == "sgpg")
    write("planner", {"camera": "p4rtk_sim", "gsd_m": 0.02, "overlap": 0.53, "rows": rows, "stage_seconds": stages,
                      "heuristic_throughput": throughput,
                      "target_town_inter_s": 30.0, "town_inter_s": town["planning_time_s"],
                      "met": {"town_inter_under_30s": town["planning_time_s"] < 30.0,
                              "sgpg_reconstructable_ge_0.95": all(r["reconstructable_fraction"] >= 0.95
                                                                  for r in rows if r["planner"] == "sgpg")}})


if __name__ == "__main__":
    main()
