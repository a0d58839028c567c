"""Planner benchmark (issue 4): full planning of built-in scenes per proxy and the oblique baseline
(the heuristic's throughput is in heuristic.py).

Prints and writes bench/results/planner.json: per scene and proxy the viewpoints, path length,
flight time, energy, planning time (with a per-stage breakdown) and reconstructable fraction.
Targets: town (inter proxy, p4rtk_sim, GSD 2 cm) planned in under 30 s on 2 cores.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from bench.common import write
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.plan.planner import PlanConfig, plan
from sgpg.primitives.candidates import GeometryConfig

SCENES = ("zhlp", "town", "school")
PROXIES = ("box", "coarse", "inter")


def main() -> None:
    rows, stages = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in SCENES:
            scene = Path(tmp) / name
            write_scene(get_spec(name), scene)
            for planner, proxies in (("sgpg", PROXIES), ("oblique", ("coarse",))):
                for proxy in proxies:
                    cfg = PlanConfig(GeometryConfig(0.02), proxy=proxy, planner=planner)
                    r = plan(scene, cfg)
                    m = {**r.metrics, "planning_time_s": r.timings["planning_time_s"]}
                    rows.append({"scene": name, "proxy": proxy, "planner": planner, **m,
                                 "route_energy_aco_j": r.plan["diagnostics"]["route"]["energy_j"],
                                 "route_energy_ortools_j": r.plan["diagnostics"].get("route_compare", {}).get("energy_j")})
                    stages[f"{name}/{proxy}/{planner}"] = r.timings["stage_seconds"]
                    print(f"{name:7s} {proxy:7s} {planner:8s} {m['n_viewpoints']:5d} vp {m['path_length_m']:7.0f} m "
                          f"{m['flight_time_s']:6.0f} s {m['energy_j'] / 1e3:7.1f} kJ plan {m['planning_time_s']:5.1f} s "
                          f"recon {100 * m['reconstructable_fraction']:5.1f}%", flush=True)
    town = next(r for r in rows if r["scene"] == "town" and r["proxy"] == "inter" and r["planner"] == "sgpg")
    write("planner", {"camera": "p4rtk_sim", "gsd_m": 0.02, "overlap": 0.53, "rows": rows, "stage_seconds": stages,
                      "target_town_inter_s": 30.0, "town_inter_s": town["planning_time_s"],
                      "met": {"town_inter_under_30s": town["planning_time_s"] < 30.0,
                              "sgpg_reconstructable_ge_0.95": all(r["reconstructable_fraction"] >= 0.95
                                                                  for r in rows if r["planner"] == "sgpg")}})


if __name__ == "__main__":
    main()
