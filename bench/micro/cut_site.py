"""A site cut out of a city model: is every building around it counted, and what does checking a plan against
the whole file cost?

    python -m bench.micro.cut_site [--n 40] [--no-old-loader]

The city is the tests' synthetic one (tests.sites.city_grid: n x n flat-roofed blocks 16 m wide on a 28 m
grid, 8-30 m tall, on a 4 m terrain TIN; n = 40 makes a 6.9 MB CityJSON, four times cjio's Delft test file).
A 60 x 60 m --bbox around its middle block is imported with the default --reach and planned at 5 cm (the
default planner); then:
- the plan and every mission file are checked against the whole source file (scenes.recheck): the closest
  any viewpoint, leg, file waypoint or way home comes to anything in it, against the margin;
- the peak memory and time of `sgpg check --against FILE` and `--against gt` (each in its own process), and
  of reading the GT with its textures as the code before did (--no-old-loader skips that: about 15 GB);
- shorter reaches: which are refused, and with what line.
Writes bench/results/cut_site.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import ROOT, write, yes

LV95 = (2600000.0, 1200000.0)
PITCH = 28.0
MEMORY_TARGET_GB = 2.0


def city(path: Path, n: int) -> Path:
    from tests.sites import city_grid, write_cityjson

    xs = np.arange(-20.0, n * PITCH + 20.0, 4.0)
    gx, gy = np.meshgrid(xs, xs)
    m = len(xs)
    tris = [t for i in range(m - 1) for j in range(m - 1)
            for t in ((i * m + j, i * m + j + 1, (i + 1) * m + j + 1), (i * m + j, (i + 1) * m + j + 1, (i + 1) * m + j))]
    terrain = {"points": [(x, y, 431.0) for x, y in zip(gx.ravel(), gy.ravel())], "triangles": tris}
    return write_cityjson(path, [dict(b, base=431.0) for b in city_grid(n=n, pitch=PITCH)], terrain=terrain,
                          origin=LV95)


def sgpg(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "eval.cli", "-q", *args], capture_output=True, text=True, cwd=ROOT)


PEAK = ("import resource, sys, time; t = time.perf_counter(); {body}; "
        "print(rc, time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20)")


def peak(body: str) -> dict:
    """Exit code, seconds and peak resident memory (GB) of a Python statement run in its own process."""
    out = subprocess.run([sys.executable, "-c", PEAK.format(body=body)], capture_output=True, text=True, cwd=ROOT)
    rc, s, gb = out.stdout.split()[-3:]
    return {"rc": int(rc), "seconds": round(float(s), 2), "peak_gb": round(float(gb), 3)}


def clearances(run: Path, source: Path) -> dict:
    """The closest approach to the whole source file of the plan and of every mission file, and its way home."""
    from eval.cli.commands import CHECK_PAD_M
    from scenes.recheck import source_near
    from sgpg.contract.records import PlanRecord, SceneRecord
    from sgpg.geometry.raycast import Raycaster
    from sgpg.mission import mission_checks
    from sgpg.route.clearance import check_flight
    from sgpg.route.flightpath import FlightPath

    plan = PlanRecord.from_json(run / "plan.json")
    scene = SceneRecord.from_folder(run / "scene")
    flight = FlightPath.from_plan(plan)
    margin = float(plan.config["sdsm"]["margin_m"])
    extent = np.array([flight.points[:, :2].min(axis=0), flight.points[:, :2].max(axis=0)])
    rc = Raycaster(source_near(source, scene, extent, margin + CHECK_PAD_M))
    c = check_flight(rc, flight, [v.id for v in plan.viewpoints], margin)
    files = mission_checks(run / "mission", plan, scene, rc)
    return {"margin_m": margin, "viewpoint_m": c.min_viewpoint_m, "leg_m": c.min_leg_m,
            "files_m": min(f["clearance_m"] for f in files),
            "way_home_m": min(f["return"]["clearance_m"] for f in files if "return" in f), "n_files": len(files),
            "inside_imported_m": plan.diagnostics.get("inside_imported_m")}


def run(n: int, old_loader: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        source = city(tmp / "city.city.json", n)
        c = (n // 2) * PITCH + 8.0
        box = f"{LV95[0] + c - 30:.0f},{LV95[1] + c - 30:.0f},{LV95[0] + c + 30:.0f},{LV95[1] + c + 30:.0f}"
        t0 = time.perf_counter()
        r = sgpg("scene", "--from-mesh", str(source), "--bbox", box, "--out", str(tmp / "run" / "scene"))
        assert r.returncode == 0, r.stderr
        scene_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        r = sgpg("plan", "--scene", str(tmp / "run" / "scene"), "--gsd", "0.05", "--out", str(tmp / "run"))
        assert r.returncode == 0, r.stderr
        plan_s = time.perf_counter() - t0
        info = json.loads((tmp / "run" / "scene" / "scene.json").read_text())["import"]["bbox"]
        plan = json.loads((tmp / "run" / "plan.json").read_text())
        out = {"city": {"blocks": n * n, "file_mb": round(source.stat().st_size / 2**20, 2)}, "bbox": box,
               "reach_m": info["reach_m"], "targets": info["objects"], "obstacles": info["obstacles"],
               "scene_s": round(scene_s, 1), "plan_s": round(plan_s, 1), "viewpoints": len(plan["viewpoints"]),
               "obstacle_samples": plan["diagnostics"]["geometry"].get("obstacle_samples", 0),
               "clearance": clearances(tmp / "run", source)}
        call = "from eval.cli import main; rc = main(['-q', 'check', '--run', {!r}, '--against', {!r}])"
        out["check_file"] = peak(call.format(str(tmp / "run"), str(source)))
        out["check_gt"] = peak(call.format(str(tmp / "run"), "gt"))
        if old_loader:
            gt = tmp / "run" / "scene" / "gt_mesh.obj"
            out["gt_with_textures"] = peak(f"import trimesh; m = trimesh.load({str(gt)!r}, force='mesh', "
                                           f"process=False); rc = 0")
        out["shorter_reaches"] = {}
        for reach in ("20", "40"):
            d = tmp / f"r{reach}"
            sgpg("scene", "--from-mesh", str(source), "--bbox", box, "--reach", reach, "--out", str(d / "scene"))
            r = sgpg("plan", "--scene", str(d / "scene"), "--gsd", "0.05", "--out", str(d))
            line = [x for x in r.stderr.splitlines() if not x.startswith("sgpg: WARNING")]
            out["shorter_reaches"][reach] = {"rc": r.returncode, "line": line[-1] if line else ""}
        return out


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("cut_site")
    if not r:
        return []
    c, f = r["clearance"], r["check_file"]
    worst = min(c["viewpoint_m"], c["leg_m"], c["files_m"], c["way_home_m"])
    refused = [k for k, v in r["shorter_reaches"].items() if v["rc"] == 2]
    return [("cut_site", f"{r['city']['blocks']}-block city ({r['city']['file_mb']} MB CityJSON), a 60 m --bbox cut: "
             f"closest approach of the plan and its {c['n_files']} files to anything in the whole file",
             f">= the {c['margin_m']:g} m margin", f"{worst:.2f} m ({r['targets']} target, {r['obstacles']} obstacle "
             f"objects; reaches {', '.join(refused) or 'none'} m refused)", yes(worst >= c["margin_m"] - 0.05)),
            ("cut_site", "peak memory of `sgpg check --against FILE` / `--against gt`", f"<= {MEMORY_TARGET_GB:g} GB",
             f"{f['peak_gb']:.2f} / {r['check_gt']['peak_gb']:.2f} GB"
             + (f" (the GT read with its textures, as before: {r['gt_with_textures']['peak_gb']:.1f} GB)"
                if "gt_with_textures" in r else ""),
             yes(max(f["peak_gb"], r["check_gt"]["peak_gb"]) <= MEMORY_TARGET_GB))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="blocks along each side of the city")
    ap.add_argument("--no-old-loader", action="store_true", help="skip the textured GT load (about 15 GB)")
    a = ap.parse_args()
    write("cut_site", run(a.n, not a.no_old_loader))


if __name__ == "__main__":
    main()
