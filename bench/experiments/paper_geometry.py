"""The geometry of the paper's overlap study (Table 2) at the real camera, from plans alone (issue 30, item 3).

zhlp planned with the paper's method (sgpg-v1) at the seven overlaps of Table 2, with the real Phantom 4 RTK
(4864 x 3648, 8.8 mm) at several GSDs on the inter proxy and on the 2.5D box and coarse proxies, and with the
1024-px simulation camera at 2 cm, beside the paper's image counts and reconstructable percents. The paper
states neither Table 2's GSD nor its proxy; this table says with which the plans have the paper's geometry (its
image counts and their growth with overlap), which a flown calibration of the surface profiles then has to
use. No flight, no reconstruction: seconds per plan.

    python -m bench.experiments.paper_geometry

Writes bench/results/paper_geometry.json. Scene seed 0, route seed 0 (plans are deterministic).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

from scipy.stats import spearmanr

from bench.common import write
from bench.experiments.table2 import OVERLAPS, TABLE2
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.geometry.camera import get_camera
from sgpg.parsing import parse_overlap
from sgpg.plan.planner import PlanConfig, plan
from sgpg.primitives.candidates import GeometryConfig

PAPER = {ov: (images, rec) for ov, (images, rec, _) in TABLE2.items()}   # images, reconstructable percent
SETTINGS = (("p4rtk", 0.007, "inter"), ("p4rtk", 0.01, "inter"), ("p4rtk", 0.013, "inter"), ("p4rtk", 0.016, "inter"),
            ("p4rtk", 0.02, "inter"), ("p4rtk_sim", 0.02, "inter"),
            ("p4rtk", 0.01, "coarse"), ("p4rtk", 0.015, "coarse"), ("p4rtk", 0.02, "coarse"),
            ("p4rtk", 0.01, "box"), ("p4rtk", 0.015, "box"), ("p4rtk", 0.02, "box"))


def _row(scene: Path, camera: str, gsd: float, proxy: str, overlap: str) -> dict:
    fwd, side = parse_overlap(overlap)
    t0 = time.perf_counter()
    r = plan(scene, PlanConfig(GeometryConfig(gsd, fwd, side), camera=camera, proxy=proxy, planner="sgpg-v1"))
    by = r.plan["diagnostics"]["n_by_primitive"]
    return {"camera": camera, "gsd_m": gsd, "proxy": proxy, "overlap": overlap, "n_images": r.metrics["n_viewpoints"],
            "polygon_views": by.get("polygon", 0), "line_views": by.get("line", 0), "point_views": by.get("point", 0),
            "reconstructable": r.metrics["reconstructable_fraction"], "plan_s": time.perf_counter() - t0,
            "paper_images": PAPER[overlap][0], "paper_reconstructable": PAPER[overlap][1] / 100}


def _setting(rows: list[dict], camera: str, gsd: float, proxy: str) -> dict:
    """One camera, GSD and proxy over the seven overlaps: how far its counts are from the paper's, and whether
    they rise and fall with overlap as the paper's do."""
    cam = get_camera(camera)
    sel = [r for r in rows if r["camera"] == camera and r["gsd_m"] == gsd and r["proxy"] == proxy]
    n, pn = [r["n_images"] for r in sel], [r["paper_images"] for r in sel]
    rec, prec = [r["reconstructable"] for r in sel], [r["paper_reconstructable"] for r in sel]
    return {"camera": camera, "gsd_m": gsd, "proxy": proxy, "distance_m": gsd * cam.fx,
            "footprint_m": [gsd * cam.width, gsd * cam.height],
            "images": n, "images_ratio_mean": sum(a / b for a, b in zip(n, pn)) / len(n),
            "log_count_error": sum(abs(math.log(a / b)) for a, b in zip(n, pn)) / len(n),
            "spearman_images": float(spearmanr(n, pn).statistic),
            "spearman_reconstructable": float(spearmanr(rec, prec).statistic),
            "growth_45_to_66": n[OVERLAPS.index("66-66")] / n[OVERLAPS.index("45-45")],
            "reconstructable_range": [min(rec), max(rec)]}


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "zhlp"
        write_scene(get_spec("zhlp"), scene)
        for camera, gsd, proxy in SETTINGS:
            for ov in OVERLAPS:
                rows.append(_row(scene, camera, gsd, proxy, ov))
                r = rows[-1]
                print(f"{camera:10s} {gsd:.3f} {proxy:6s} {ov:6s} {r['n_images']:4d} images (paper {r['paper_images']}), "
                      f"reconstructable {100 * r['reconstructable']:.1f}% (paper {100 * r['paper_reconstructable']:.1f})",
                      flush=True)
    settings = [_setting(rows, *s) for s in SETTINGS]
    best = min((s for s in settings if s["camera"] == "p4rtk"), key=lambda s: s["log_count_error"])
    write("paper_geometry", {"scene": "zhlp", "planner": "sgpg-v1", "overlaps": list(OVERLAPS),
                             "paper": PAPER, "rows": rows, "settings": settings,
                             "closest": {k: best[k] for k in ("camera", "gsd_m", "proxy", "log_count_error")},
                             "paper_growth_45_to_66": 97 / 66})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    d = load("paper_geometry")
    if not d:
        return []
    out = []
    for s in d["settings"]:
        out.append(("paper_geometry", f"zhlp Table 2 plans, {s['camera']} at {100 * s['gsd_m']:.1f} cm, {s['proxy']} proxy "
                    f"({s['distance_m']:.0f} m away, footprint {s['footprint_m'][0]:.0f} x {s['footprint_m'][1]:.0f} m)",
                    "-", f"{min(s['images'])}-{max(s['images'])} images (paper 59-97), x{s['growth_45_to_66']:.2f} from "
                    f"45-45 to 66-66 (paper x{d['paper_growth_45_to_66']:.2f}); rank correlation with the paper's counts "
                    f"{s['spearman_images']:+.2f}, reconstructable {100 * s['reconstructable_range'][0]:.1f}-"
                    f"{100 * s['reconstructable_range'][1]:.1f}%", "-"))
    return out


if __name__ == "__main__":
    main()
