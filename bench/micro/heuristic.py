"""Heuristic throughput (issue 8.2) on the `town` plan (inter proxy, p4rtk_sim, GSD 2 cm):

- visibility (which views see which samples) with and without the occlusion ray casts, as sample-view
  candidates per second;
- H from a visibility table as view pairs per second, against a plain per-pair Python loop over the
  same samples (which must give the same H: checked);
- the incremental cost of adding one view to a set (h_gain_of_view + appending to the table, what the
  submodular selection does per chosen view) against recomputing H of the affected samples from scratch.

    python -m bench.micro.heuristic
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import repeat, write
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.geometry.camera import get_camera
from sgpg.plan.planner import PlanConfig, cam_rotations, plan
from sgpg.primitives.candidates import GeometryConfig
from sgpg.primitives.sampling import POINT
from sgpg.reconstructability.heuristic import (
    HeuristicConfig,
    ViewTable,
    h_gain_of_view,
    h_values,
    visibility,
)
from sgpg.reconstructability.submodular import GrowingTable

GSD = 0.02


def h_python(table: ViewTable, rows, dmax: float, cfg: HeuristicConfig) -> list[float]:
    """The reference: H sample by sample, pair by pair, in plain Python (math module)."""
    def logistic(x, k, x0):
        return 1.0 / (1.0 + math.exp(-k * (x - x0)))

    out = []
    for r in rows:
        views = [k for k in range(table.view.shape[1]) if table.view[r, k] >= 0]
        d = table.dirs[r].tolist()
        dist, cosn = table.dist[r].tolist(), table.cosn[r].tolist()
        h = 0.0
        for a in range(len(views)):
            for b in range(a + 1, len(views)):
                i, j = views[a], views[b]
                c = max(-1.0, min(1.0, d[i][0] * d[j][0] + d[i][1] * d[j][1] + d[i][2] * d[j][2]))
                ang = math.acos(c)
                w1 = logistic(ang, cfg.k1, cfg.alpha1)
                w3 = 1.0 - logistic(ang, cfg.k3, cfg.alpha3)
                w2 = 1.0 - min(max(dist[i], dist[j]) / dmax, 1.0)
                h += w1 * w3 * w2 * max(0.0, min(1.0, min(cosn[i], cosn[j])))
        out.append(h)
    return out


def main() -> None:
    cam = get_camera("p4rtk_sim")
    cfg = HeuristicConfig()
    dmax = cfg.dmax_factor * cam.distance_for_gsd(GSD)
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "town"
        write_scene(get_spec("town"), scene)
        r = plan(scene, PlanConfig(GeometryConfig(GSD), proxy="inter", planner="sgpg"))
    geo, vp = r.geometry, r.viewpoints
    s = geo.samples
    R = cam_rotations(vp)
    res = {"samples": len(s), "views": len(vp)}
    for occl in (False, True):
        t_vis, table = repeat(lambda: visibility(s.position, s.normal, vp.position, R, cam, dmax, cfg,
                                                 geo.raycaster if occl else None))
        cands = len(s) * min(len(vp), 3 * cfg.max_views_per_sample)
        res["occlusion" if occl else "no_occlusion"] = {
            "visibility": t_vis, "sample_view_candidates": cands,
            "candidates_per_s": cands / t_vis["median_s"], "visible_pairs": int(table.counts().sum())}
    k = table.counts()
    pairs = float((k * (k - 1) / 2).sum())
    t_h, H = repeat(lambda: h_values(table, dmax, cfg))
    # plain Python on a subset (whole-set time extrapolated from its pairs per second)
    rows = np.flatnonzero(k >= 2)[:300]
    sub_pairs = float((k[rows] * (k[rows] - 1) / 2).sum())
    t0 = time.perf_counter()
    Hp = h_python(table, rows.tolist(), dmax, cfg)
    t_py = time.perf_counter() - t0
    max_diff = float(np.abs(np.array(Hp) - H[rows]).max())
    if max_diff > 1e-9:
        raise AssertionError(f"vectorised H differs from the per-pair loop by {max_diff}")
    res["h"] = {"view_pairs": pairs, "time": t_h, "pairs_per_s": pairs / t_h["median_s"],
                "python_loop_pairs": sub_pairs, "python_loop_s": t_py, "python_pairs_per_s": sub_pairs / t_py,
                "speedup": (pairs / t_h["median_s"]) / (sub_pairs / t_py), "max_abs_diff": max_diff}
    # incremental: add the point-primitive candidate views one at a time to the polygon/line views
    v1 = vp.subset(vp.kind != POINT)
    points = geo.viewpoints.subset(geo.viewpoints.kind == POINT)
    cand = points.subset(np.arange(len(points)) < 60)
    t1 = visibility(s.position, s.normal, v1.position, cam_rotations(v1), cam, dmax, cfg, geo.raycaster)
    tc = visibility(s.position, s.normal, cand.position, cam_rotations(cand), cam, dmax, cfg, geo.raycaster)
    grow = GrowingTable(t1)
    Hi = h_values(t1, dmax, cfg)
    t_inc = t_full = 0.0
    n_added = 0
    for c in range(len(cand)):
        rr, kk = np.nonzero(tc.view == c)
        if len(rr) == 0:
            continue
        t0 = time.perf_counter()
        dH = h_gain_of_view(grow.table(), rr, tc.dirs[rr, kk], tc.dist[rr, kk], tc.cosn[rr, kk], dmax, cfg)
        Hi[rr] += dH
        grow.append(rr, 10_000_000 + c, tc.dirs[rr, kk], tc.dist[rr, kk], tc.cosn[rr, kk])
        t_inc += time.perf_counter() - t0
        t0 = time.perf_counter()
        gt = grow.table()
        sub = ViewTable(gt.view[rr], gt.dirs[rr], gt.dist[rr], gt.cosn[rr])
        Hf = h_values(sub, dmax, cfg)                     # from scratch, the affected samples only
        t_full += time.perf_counter() - t0
        if not np.allclose(Hf, Hi[rr], atol=1e-9):
            raise AssertionError("incremental H differs from recomputation")
        n_added += 1
    res["incremental"] = {"views_added": n_added, "incremental_ms_per_view": 1e3 * t_inc / max(n_added, 1),
                          "recompute_ms_per_view": 1e3 * t_full / max(n_added, 1),
                          "speedup": t_full / max(t_inc, 1e-12)}
    print(f"visibility: {res['no_occlusion']['candidates_per_s'] / 1e6:.2f} M candidates/s without occlusion, "
          f"{res['occlusion']['candidates_per_s'] / 1e6:.2f} M with")
    print(f"H: {res['h']['pairs_per_s'] / 1e6:.2f} M pairs/s vectorised vs {res['h']['python_pairs_per_s'] / 1e6:.3f} M "
          f"pairs/s plain Python ({res['h']['speedup']:.0f}x)")
    print(f"adding one view: {res['incremental']['incremental_ms_per_view']:.2f} ms incremental vs "
          f"{res['incremental']['recompute_ms_per_view']:.2f} ms recomputed ({res['incremental']['speedup']:.1f}x)")
    write("heuristic", {"scene": "town", "proxy": "inter", "gsd_m": GSD, **res})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    h = load("heuristic")
    if h:
        out.append(("heuristic", "visibility, sample-view candidates/s (without / with occlusion)", "-",
                    f"{h['no_occlusion']['candidates_per_s'] / 1e6:.2f} M / {h['occlusion']['candidates_per_s'] / 1e6:.2f} M", "-"))
        out.append(("heuristic", "H, view pairs/s vs a plain per-pair Python loop", "-",
                    f"{h['h']['pairs_per_s'] / 1e6:.1f} M vs {h['h']['python_pairs_per_s'] / 1e6:.2f} M ({h['h']['speedup']:.0f}x)", "-"))
        inc = h["incremental"]
        out.append(("heuristic", "adding one view: incremental vs recomputing H of its samples", "-",
                    f"{inc['incremental_ms_per_view']:.2f} ms vs {inc['recompute_ms_per_view']:.2f} ms ({inc['speedup']:.1f}x)", "-"))
    return out


if __name__ == "__main__":
    main()
