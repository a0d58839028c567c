"""Planner scaling (issue 8.1): full SGP-G planning time and peak memory against site area (campus
generator, 1,000 to 225,000 m^2) and against proxy faces (the town GT mesh subdivided, ~16k to ~1M
faces), with the per-stage breakdown and the fitted growth exponent (slope of log time on log size).

Each case runs in a fresh child process so that its peak resident memory (ru_maxrss) is its own;
the child also reports the resident memory after the imports, before planning.
Targets on 2 cores: town scale (~10k m^2, ~50k faces) <= 10 s; 225,000 m^2 <= 60 s; growth close to
linear. Planning time excludes the OR-Tools comparison tour (a diagnostic, off here).

    python -m bench.micro.scaling [--quick]
    python -m bench.micro.scaling --planner sgpg-share --areas 40000,225000 --no-faces   # -> scaling_sgpg-share.json
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench.common import ROOT, write, yes

AREAS = (1_000, 4_000, 16_000, 60_000, 225_000)
SUBDIVISIONS = (0, 1, 2, 3)          # town GT mesh: 16k, 64k, 257k, 1.03M faces
GSD = 0.02


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child(kind: str, value: int, workdir: Path, planner: str) -> dict:
    """One planning case (runs in the child process)."""
    import trimesh

    from scenes.build import write_scene
    from scenes.catalog import get_spec
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig

    scene = workdir / "scene"
    if kind == "area":
        write_scene(get_spec("campus", 0, area_m2=float(value)), scene)
        proxy = "inter"
    else:
        write_scene(get_spec("town", 0), scene)
        mesh = trimesh.load(scene / "gt_mesh.obj", force="mesh", process=True)
        mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
        for _ in range(value):
            mesh = mesh.subdivide()
        mesh.export(scene / "proxy_inter.obj")
        meta = json.loads((scene / "scene.json").read_text())
        meta["proxies"]["inter"]["n_faces"] = int(len(mesh.faces))
        (scene / "scene.json").write_text(json.dumps(meta))
        proxy = "inter"
    faces = json.loads((scene / "scene.json").read_text())["proxies"][proxy]["n_faces"]
    rss0 = _rss_mb()
    cfg = PlanConfig(GeometryConfig(GSD), proxy=proxy, planner=planner)
    r = plan(scene, cfg)
    d = r.plan["diagnostics"]
    bounds = json.loads((scene / "scene.json").read_text())["bounds"]
    area = (bounds["max"][0] - bounds["min"][0]) * (bounds["max"][1] - bounds["min"][1])
    return {"kind": kind, "value": value, "planner": planner, "site_area_m2": area, "proxy_faces": int(faces),
            "viewpoints": r.metrics["n_viewpoints"], "samples": d.get("samples"),
            "planning_s": r.timings["planning_time_s"], "stage_s": r.timings["stage_seconds"],
            "reconstructable": r.metrics["reconstructable_fraction"],
            "rss_after_imports_mb": rss0, "peak_rss_mb": _rss_mb()}


def run_case(kind: str, value: int, planner: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, "-m", "bench.micro.scaling", "--child", kind, str(value), tmp, planner],
                             capture_output=True, text=True, cwd=ROOT)
        if out.returncode != 0:
            return {"kind": kind, "value": value, "error": out.stderr.strip().splitlines()[-1:]}
        return json.loads(out.stdout.strip().splitlines()[-1])


def exponent(x, y) -> float:
    """Slope of log y on log x (least squares): 1 means linear growth."""
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--child", nargs=4, metavar=("KIND", "VALUE", "DIR", "PLANNER"))
    ap.add_argument("--quick", action="store_true", help="the two smallest cases of each sweep only")
    ap.add_argument("--planner", default="sgpg", help="the planner (the published scaling.json is sgpg's; others "
                    "write scaling_PLANNER.json)")
    ap.add_argument("--areas", default=None, help="only these campus areas, m^2 (comma-separated)")
    ap.add_argument("--no-faces", action="store_true", help="no proxy-face sweep")
    a = ap.parse_args()
    if a.child:
        kind, value, d, planner = a.child
        print(json.dumps(child(kind, int(value), Path(d), planner)))
        return
    areas = AREAS[:2] if a.quick else AREAS
    if a.areas:
        areas = tuple(int(float(x)) for x in a.areas.split(","))
    subs = () if a.no_faces else SUBDIVISIONS[:2] if a.quick else SUBDIVISIONS
    rows = []
    for kind, values in (("area", areas), ("faces", subs)):
        for v in values:
            r = run_case(kind, v, a.planner)
            rows.append(r)
            if "error" in r:
                print(f"{kind} {v}: FAILED {r['error']}", flush=True)
                continue
            top = max(r["stage_s"], key=r["stage_s"].get)
            print(f"{kind:5s} area {r['site_area_m2']:9.0f} m2 faces {r['proxy_faces']:8d} vp {r['viewpoints']:6d} "
                  f"plan {r['planning_s']:6.1f} s peak {r['peak_rss_mb']:6.0f} MB (slowest stage {top} "
                  f"{r['stage_s'][top]:.1f} s)", flush=True)
    ok = [r for r in rows if "error" not in r]
    by_area = [r for r in ok if r["kind"] == "area"]
    by_faces = [r for r in ok if r["kind"] == "faces"]
    fit = {}
    if len(by_area) >= 2:
        fit["time_vs_area"] = exponent([r["site_area_m2"] for r in by_area], [r["planning_s"] for r in by_area])
        fit["time_vs_viewpoints"] = exponent([r["viewpoints"] for r in by_area], [r["planning_s"] for r in by_area])
        fit["peak_rss_vs_area"] = exponent([r["site_area_m2"] for r in by_area],
                                           [r["peak_rss_mb"] - r["rss_after_imports_mb"] + 1 for r in by_area])
    if len(by_faces) >= 2:
        fit["time_vs_faces"] = exponent([r["proxy_faces"] for r in by_faces], [r["planning_s"] for r in by_faces])
    big = [r for r in by_area if r["value"] == 225_000]
    town = [r for r in by_faces if r["value"] == 1]          # town site, 64k faces
    met = {"campus_225k_le_60s": bool(big and big[0]["planning_s"] <= 60.0) if big else None,
           "town_scale_le_10s": bool(town and town[0]["planning_s"] <= 10.0) if town else None,
           "near_linear_area": bool(fit.get("time_vs_area", 9) <= 1.2) if "time_vs_area" in fit else None}
    print("fitted exponents:", {k: round(v, 2) for k, v in fit.items()}, "met:", met)
    write("scaling" if a.planner == "sgpg" else f"scaling_{a.planner}", {"planner": a.planner, "gsd_m": GSD, "camera": "p4rtk_sim", "overlap": 0.53, "rows": rows, "exponents": fit,
                      "targets": {"town_scale_s": 10.0, "campus_225k_s": 60.0, "exponent": "close to 1"},
                      "met": met})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    s = load("scaling")
    if s:
        ok = [r for r in s["rows"] if "error" not in r]
        for r in ok:
            what = (f"planning, campus {r['site_area_m2']:,.0f} m^2 ({r['proxy_faces']:,} faces, {r['viewpoints']:,} views)"
                    if r["kind"] == "area" else
                    f"planning, town with {r['proxy_faces']:,} proxy faces ({r['viewpoints']:,} views)")
            target, met = "-", None
            if r["kind"] == "area" and r["value"] == 225_000:
                target, met = "<= 60 s", r["planning_s"] <= 60
            if r["kind"] == "faces" and r["value"] == 1:
                target, met = "<= 10 s (town scale)", r["planning_s"] <= 10
            out.append(("scaling", what, target, f"{r['planning_s']:.1f} s, peak {r['peak_rss_mb']:,.0f} MB", yes(met)))
        for r in s["rows"]:
            if "error" in r:
                out.append(("scaling", f"{r['kind']} {r['value']}", "-", f"failed: {r['error']}", "**no**"))
        e = s.get("exponents", {})
        if "time_vs_area" in e:
            out.append(("scaling", "growth exponent of planning time (log-log slope)", "close to 1",
                        f"{e['time_vs_area']:.2f} vs area, {e.get('time_vs_viewpoints', float('nan')):.2f} vs views, "
                        f"{e.get('time_vs_faces', float('nan')):.2f} vs faces", yes(e["time_vs_area"] <= 1.2)))
    return out


if __name__ == "__main__":
    main()
