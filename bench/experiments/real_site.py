"""A real site, imported and planned on every proxy: the numbers that say whether a mission over it
can be trusted. Give your own file (open LoD2 city models are widely published):

    python -m bench.experiments.real_site SITE.city.json [--bbox XMIN,YMIN,XMAX,YMAX] [--crs EPSG:N] [--gsd 0.02]
        [--true-ground Z] [--name NAME]

For each proxy: the ground height found (against --true-ground when given), the proxy's deficit, the
planning time and viewpoints, and the plan's closest viewpoint and leg sample to the GT (the real
surfaces) with the counts inside the GT and within 1.5 m; plus the latitude/longitude error of the
site's farthest GT vertex against pyproj's direct transform of the same source point. Writes
bench/results/real_site_NAME.json.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import write
from eval.cli import main as sgpg


def _latlon_error(scene: Path, source: Path, crs: str | None, bbox) -> float | None:
    """Metres between the exported lat/lon of the farthest GT vertex and pyproj's transform of its source point."""
    from pyproj import Transformer

    from scenes.importer import read_source
    from sgpg.contract.records import SceneRecord
    from sgpg.mission.geodesy import enu_to_geodetic
    from sgpg.site.proxy import read_mesh

    rec = SceneRecord.from_folder(scene)
    info = rec.raw.get("import", {})
    crs = crs or info.get("source_crs")
    if crs is None or rec.origin is None:
        return None
    from scipy.spatial import cKDTree

    from scenes.georef import make_georef

    src = read_source(source, "m", bbox, None).vertices()
    gt = read_mesh(rec.gt_path(scene)).vertices
    c = (src[:, :2].min(axis=0) + src[:, :2].max(axis=0)) / 2
    geo = make_georef(crs, None, c, float(info["ground"]["z_source"]))
    k = int(np.argmax(np.hypot(*(src[:, :2] - c).T)))           # the source vertex farthest from the centre
    gap, j = cKDTree(gt).query(geo.to_enu(src[k:k + 1])[0])     # the GT vertex it became (written to gt_mesh.obj)
    assert gap < 1e-3, gap
    lat, lon, _ = enu_to_geodetic(gt[j][None], rec.origin)[0]
    lon_ref, lat_ref = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(src[k, 0], src[k, 1])
    return float(np.hypot((lat - lat_ref) * 111_320.0, (lon - lon_ref) * 111_320.0 * np.cos(np.radians(lat))))


def _clearance(run: Path, margin: float = 1.5) -> dict:
    from sgpg.contract.records import PlanRecord, SceneRecord
    from sgpg.geometry.raycast import Raycaster
    from sgpg.route.clearance import leg_samples
    from sgpg.route.flightpath import FlightPath
    from sgpg.site.proxy import read_mesh

    plan = PlanRecord.from_json(run / "plan.json")
    rec = SceneRecord.from_folder(run / "scene")
    gt = read_mesh(rec.gt_path(run / "scene"))
    rc = Raycaster(gt)
    path = FlightPath.from_plan(plan)
    vp = path.points[path.photo]
    pts, _ = leg_samples(path.points[:-1], path.points[1:])
    d_vp, d_leg = rc.distance(vp), rc.distance(pts)
    up = np.tile([0.0, 0.0, 1.0], (len(vp), 1))
    inside = int(rc.inside_solid(vp, up).sum())
    return {"min_viewpoint_m": float(d_vp.min()), "min_leg_m": float(d_leg.min()), "viewpoints_inside": inside,
            "viewpoints_within_1_5m": int((d_vp < margin).sum()), "leg_samples_within_1_5m": int((d_leg < margin).sum())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("site")
    ap.add_argument("--bbox")
    ap.add_argument("--crs")
    ap.add_argument("--gsd", default="0.02")
    ap.add_argument("--true-ground", type=float)
    ap.add_argument("--ground-z", help="passed to the import (sites it cannot tell the ground of)")
    ap.add_argument("--name")
    a = ap.parse_args()
    name = a.name or Path(a.site).stem.replace(".city", "")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene"
        args = ["-q", "scene", "--from-mesh", a.site, "--out", str(scene)] + (["--bbox", a.bbox] if a.bbox else []) \
            + (["--crs", a.crs] if a.crs else []) + (["--ground-z", a.ground_z] if a.ground_z else [])
        t0 = time.perf_counter()
        assert sgpg(args) == 0
        import_s = time.perf_counter() - t0
        meta = json.loads((scene / "scene.json").read_text())
        ground = meta["import"]["ground"]
        bbox = tuple(float(v) for v in a.bbox.split(",")) if a.bbox else None
        err = _latlon_error(scene, Path(a.site), a.crs, bbox)
        for proxy in ("inter", "coarse", "box"):
            run = Path(tmp) / proxy
            t0 = time.perf_counter()
            rc = sgpg(["-q", "plan", "--scene", str(scene), "--proxy", proxy, "--gsd", a.gsd, "--out", str(run)])
            plan_s = time.perf_counter() - t0
            plan = json.loads((run / "plan.json").read_text()) if rc == 0 else {}
            row = {"proxy": proxy, "deficit": meta["proxies"][proxy]["deficit"], "plan_s": plan_s,
                   "viewpoints": plan.get("metrics", {}).get("n_viewpoints"),
                   "margin_used_m": plan.get("config", {}).get("sdsm", {}).get("margin_m")}
            if rc == 0:
                row |= _clearance(run)
            rows.append(row)
            print(json.dumps(row), flush=True)
    write(f"real_site_{name}", {"site": Path(a.site).name, "bbox": a.bbox, "gsd_m": float(a.gsd),
                                "import_s": import_s, "ground": ground, "true_ground": a.true_ground,
                                "latlon_error_m": err, "proxies": rows})


if __name__ == "__main__":
    main()
