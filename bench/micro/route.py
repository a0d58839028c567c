"""Route quality (issue 8.4): ACO (the planner's solver: ant colony system + 2-opt over nearest-20
candidate lists) against OR-Tools (guided local search, fixed time limit) and nearest neighbour
(with and without 2-opt): tour energy, length and solve time, on the viewpoints of the built-in
scenes (inter proxy, GSD 2 cm, obstacles and climb-over detours included) and on random instances
of 100 to 2,000 nodes (no obstacles). Ratios are to the ACO tour of the same instance.

    python -m bench.micro.route [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import write
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.plan.planner import PlanConfig, choose_home, plan
from sgpg.primitives.candidates import GeometryConfig
from sgpg.route.solver import (
    LegCosts,
    RouteConfig,
    candidate_lists,
    nearest_neighbour,
    solve_route,
    tour_cost,
)

SCENES = ("zhlp", "town", "school")
RANDOM_N = (100, 500, 1000, 2000)
ORTOOLS_S = 10.0


def tour_length(pos: np.ndarray, order: list[int], legs: list[np.ndarray]) -> float:
    total = 0.0
    for k, (a, b) in enumerate(zip(order, order[1:] + order[:1])):
        pts = np.vstack([pos[a], legs[k], pos[b]])
        total += float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return total


def compare(pos, yaw, pitch, sdsm, seed: int = 0) -> dict:
    cfg = RouteConfig(seed=seed, ortools_seconds=ORTOOLS_S)
    out = {}
    for solver in ("aco", "ortools", "nn"):
        r = solve_route(pos, yaw, pitch, sdsm, cfg, solver=solver)
        out[solver if solver != "nn" else "nn_2opt"] = {"energy_j": r.cost_j, "length_m": tour_length(pos, r.order, r.legs),
                                                         "seconds": r.seconds}
    # plain nearest neighbour, no improvement (the usual baseline)
    t0 = time.perf_counter()
    costs = LegCosts(pos, yaw, pitch, sdsm)
    nbr, _ = candidate_lists(costs, cfg.n_neighbours)
    t = nearest_neighbour(costs, nbr)
    e = tour_cost(t, costs)
    out["nn"] = {"energy_j": e, "length_m": tour_length(pos, t, [costs.via(a, b) for a, b in zip(t, t[1:] + t[:1])]),
                 "seconds": time.perf_counter() - t0}
    ref = out["aco"]
    for v in out.values():
        v["energy_vs_aco"] = v["energy_j"] / ref["energy_j"]
        v["length_vs_aco"] = v["length_m"] / ref["length_m"]
    return out


def show(label: str, n: int, res: dict) -> None:
    cells = "  ".join(f"{k} {v['energy_vs_aco']:.3f}x/{v['seconds']:.1f}s" for k, v in res.items())
    print(f"{label:14s} n={n:5d}  {cells}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    rows = []
    scenes = SCENES[:1] if a.quick else SCENES
    with tempfile.TemporaryDirectory() as tmp:
        for name in scenes:
            scene = Path(tmp) / name
            write_scene(get_spec(name), scene)
            r = plan(scene, PlanConfig(GeometryConfig(0.02), proxy="inter", planner="sgpg"))
            vp, sdsm = r.viewpoints, r.geometry.sdsm
            home = choose_home(sdsm)
            pos = np.vstack([home, vp.position])
            yaw = np.r_[0.0, np.degrees(vp.yaw)]
            pitch = np.r_[0.0, np.degrees(vp.pitch)]
            res = compare(pos, yaw, pitch, sdsm)
            rows.append({"instance": name, "nodes": len(pos), "obstacles": True, **res})
            show(name, len(pos), res)
    rng = np.random.default_rng(0)
    for n in (RANDOM_N[:2] if a.quick else RANDOM_N):
        side = 25.0 * np.sqrt(n)                       # ~ the viewpoint density of a plan (one per 625 m^2)
        pos = np.c_[rng.uniform(0, side, (n, 2)), rng.uniform(30, 60, n)]
        yaw, pitch = rng.uniform(-180, 180, n), rng.uniform(-90, 0, n)
        res = compare(pos, yaw, pitch, None)
        rows.append({"instance": f"random{n}", "nodes": n, "obstacles": False, **res})
        show(f"random{n}", n, res)
    worst = max(r["aco"]["energy_j"] / r["ortools"]["energy_j"] for r in rows)
    write("route", {"ortools_seconds": ORTOOLS_S, "rows": rows,
                    "aco_energy_vs_ortools_worst": worst,
                    "aco_beats_nn_everywhere": all(r["nn"]["energy_vs_aco"] >= 1.0 for r in rows)})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    rt = load("route")
    if rt:
        for r in rt["rows"]:
            out.append(("route", f"{r['instance']} ({r['nodes']} nodes): energy / length vs ACO", "-",
                        f"OR-Tools {r['ortools']['energy_vs_aco']:.3f} / {r['ortools']['length_vs_aco']:.3f}, "
                        f"NN+2-opt {r['nn_2opt']['energy_vs_aco']:.3f} / {r['nn_2opt']['length_vs_aco']:.3f}, "
                        f"NN {r['nn']['energy_vs_aco']:.3f} / {r['nn']['length_vs_aco']:.3f}; ACO {r['aco']['seconds']:.1f} s, "
                        f"OR-Tools {r['ortools']['seconds']:.0f} s", "-"))
    return out


if __name__ == "__main__":
    main()
