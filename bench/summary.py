"""Write the table of bench/README.md from bench/results/*.json (run by `make bench` after the
benchmarks), between the markers <!-- results --> and <!-- /results -->. Missing results are
listed as not run; nothing here measures anything.

    python bench/summary.py
"""

from __future__ import annotations

import json
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"


def _load(name: str) -> dict | None:
    p = RESULTS / f"{name}.json"
    return json.loads(p.read_text()) if p.is_file() else None


def _yes(v) -> str:
    return "-" if v is None else ("yes" if v else "**no**")


def rows() -> list[tuple[str, str, str, str, str]]:
    out = []
    g = _load("geometry")
    if g:
        out.append(("geometry", f"segmentation + primitives, {g['proxy_faces']:,}-face proxy", "< 5 s",
                    f"{g['segment_plus_primitives_median_s']:.2f} s", _yes(g["met"]["segment_plus_primitives"])))
        out.append(("geometry", f"SDSM of {g['sdsm_area_m2']:,.0f} m^2 at 1 m", "< 5 s", f"{g['sdsm']['median_s']:.3f} s",
                    _yes(g["met"]["sdsm"])))
    s = _load("scaling")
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
            out.append(("scaling", what, target, f"{r['planning_s']:.1f} s, peak {r['peak_rss_mb']:,.0f} MB", _yes(met)))
        for r in s["rows"]:
            if "error" in r:
                out.append(("scaling", f"{r['kind']} {r['value']}", "-", f"failed: {r['error']}", "**no**"))
        e = s.get("exponents", {})
        if "time_vs_area" in e:
            out.append(("scaling", "growth exponent of planning time (log-log slope)", "close to 1",
                        f"{e['time_vs_area']:.2f} vs area, {e.get('time_vs_viewpoints', float('nan')):.2f} vs views, "
                        f"{e.get('time_vs_faces', float('nan')):.2f} vs faces", _yes(e["time_vs_area"] <= 1.2)))
    h = _load("heuristic")
    if h:
        out.append(("heuristic", "visibility, sample-view candidates/s (without / with occlusion)", "-",
                    f"{h['no_occlusion']['candidates_per_s'] / 1e6:.2f} M / {h['occlusion']['candidates_per_s'] / 1e6:.2f} M", "-"))
        out.append(("heuristic", "H, view pairs/s vs a plain per-pair Python loop", "-",
                    f"{h['h']['pairs_per_s'] / 1e6:.1f} M vs {h['h']['python_pairs_per_s'] / 1e6:.2f} M ({h['h']['speedup']:.0f}x)", "-"))
        inc = h["incremental"]
        out.append(("heuristic", "adding one view: incremental vs recomputing H of its samples", "-",
                    f"{inc['incremental_ms_per_view']:.2f} ms vs {inc['recompute_ms_per_view']:.2f} ms ({inc['speedup']:.1f}x)", "-"))
    e = _load("economy")
    if e:
        for r in e["rows"]:
            out.append(("economy", f"{r['scene']}: polygon+line views / coverage bound", f"<= {e['target_ratio_polygon_line']}x",
                        f"{r['polygon_line_views']} / {r['bound_polygons']:.0f} = {r['ratio_polygon_line']:.2f}x "
                        f"(polygons alone {r['ratio_polygon_only']:.2f}x); all {r['sgpg_images']} vs oblique "
                        f"{r['oblique_images']}, nadir {r['nadir_images']}", _yes(e["met"][r["scene"]])))
    rt = _load("route")
    if rt:
        for r in rt["rows"]:
            out.append(("route", f"{r['instance']} ({r['nodes']} nodes): energy / length vs ACO", "-",
                        f"OR-Tools {r['ortools']['energy_vs_aco']:.3f} / {r['ortools']['length_vs_aco']:.3f}, "
                        f"NN+2-opt {r['nn_2opt']['energy_vs_aco']:.3f} / {r['nn_2opt']['length_vs_aco']:.3f}, "
                        f"NN {r['nn']['energy_vs_aco']:.3f} / {r['nn']['length_vs_aco']:.3f}; ACO {r['aco']['seconds']:.1f} s, "
                        f"OR-Tools {r['ortools']['seconds']:.0f} s", "-"))
    sim = _load("sim")
    if sim:
        rtf = [v["physics_rtf"] for v in sim["scenes"].values()]
        fps = [v["render_fps"] for v in sim["scenes"].values()]
        out.append(("sim", "physics real-time factor in transit", ">= 20x", f"{min(rtf):.0f}-{max(rtf):.0f}x", _yes(sim["met"]["physics_rtf"])))
        out.append(("sim", "render fps at 1024x768 (llvmpipe)", ">= 10", f"{min(fps):.1f}-{max(fps):.1f}", _yes(sim["met"]["render_fps"])))
    rc = _load("recon")
    if rc:
        for r in rc["rows"]:
            out.append(("recon", f"{r['run']}: {r['images']} images", "-",
                        f"SfM {r['sfm_total_s_per_image']:.2f} s/image, dense {r['dense_s_per_reference']:.2f} s/image, "
                        f"end to end {r['end_to_end_min']:.1f} min", "-"))
    return out + harness_rows()


def harness_rows() -> list[tuple[str, str, str, str, str]]:
    """End-to-end speed, the gate's sensitivity, sgpg-global against random ablation."""
    out = []
    for name in ("speed_mini", "speed_town"):
        sp = _load(name)
        if sp:
            new, old = sp["runs"]["new"], sp["runs"].get("old")
            vs = f" vs {old['wall_s'] / 60:.1f} min for {Path(old['code']).name}" if old else ""
            target, met = ("<= 1/3 of the old code", sp["time_ratio_new_to_old"] <= 1 / 3) if old else ("< 15 min", new["wall_s"] < 900)
            out.append(("speed", f"{sp['scene']} at {sp['gsd_m'] * 100:g} cm end to end ({new['n_images']} images)", target,
                        f"{new['wall_s'] / 60:.1f} min{vs}, F {100 * new['fscore_0.1']:.2f}%, "
                        f"{new['n_registered']}/{new['n_images']} registered", _yes(met)))
    se = _load("sensitivity_mini")
    if se:
        by = se["by_fraction"]
        out.append(("sensitivity", "mini: F at 0 / 10 / 25 / 50% of views removed (mean of 3)", "gate passes 0%, fails 25%",
                    " / ".join(f"{100 * by[k]['fscore_mean']:.1f}%" for k in sorted(by, key=float)),
                    _yes(set(by["0.0"]["gate"]) == {"pass"} and set(by["0.25"]["gate"]) == {"fail"})))
    gl = _load("global_mini")
    if gl:
        rows = {r["run"]: r for r in gl["rows"]}
        pairs = [(k, next((r for n, r in rows.items() if n.startswith("random") and r["n_images"] == v["n_images"]), None))
                 for k, v in rows.items() if k.startswith("global")]
        text = "; ".join(f"{rows[k]['n_images']} images {100 * rows[k]['fscore_0.1']:.1f}% vs {100 * r['fscore_0.1']:.1f}%"
                         for k, r in pairs if r)
        out.append(("global", "mini: sgpg-global vs random ablation to the same image count, F", "beats random", text,
                    _yes(all(rows[k]["fscore_0.1"] > r["fscore_0.1"] for k, r in pairs if r))))
    return out + share_rows() + floor_rows() + step_rows()


def floor_rows() -> list[tuple[str, str, str, str, str]]:
    """bench_share_floor: the fewest views the reconstructability model allows at 2 cm (issue 15's planning targets)."""
    fl = _load("share_floor")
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
                    _yes(few["views_vs_sgpg"] <= 0.5 and d["lowest_ratio_within_slack"] <= 1.6)))
    return out


def step_rows() -> list[tuple[str, str, str, str, str]]:
    """sgpg-share's selection stop (bench_share --lam), the flight step and the dense image scale."""
    out = []
    lam = _load("share_lam")
    if lam:
        for r in lam["end_to_end"]:
            if "lam" in r:
                town = r["scene"] == "town"
                met = (r["n_images"] <= 250 and r["fscore_0.1"] >= 0.895) if town else None
                out.append(("share", f"{r['scene']} at {100 * lam['gsd_m']:g} cm: sgpg-share, lam {r['lam']:g}",
                            "<= 250 images, F >= 89.5%" if town else "-",
                            f"{r['n_images']} images ({r['n_registered']} registered) F {100 * r['fscore_0.1']:.2f}%",
                            _yes(met)))
    var = _load("share_variants")
    if var:
        rows = {r["variant"]: r for r in var["end_to_end"]}
        paper = rows.get("sgpg")
        town = next((r["n_images"] for r in (_load("share") or {}).get("end_to_end", []) if r["run"] == "town_sgpg"), None)
        for name, r in rows.items():
            if name == "sgpg" or not paper or town is None:
                continue
            met = (r["n_images"] < paper["n_images"] and r["fscore_0.1"] >= paper["fscore_0.1"] - 0.005
                   and r["town_views"] < town)
            out.append(("share", f"mini at {100 * var['gsd_m']:g} cm: sgpg-share {name}",
                        "fewer images than sgpg on mini and town, F within 0.5 pt",
                        f"{r['n_images']} images ({r['n_registered']} registered) F {100 * r['fscore_0.1']:.2f}% vs sgpg "
                        f"{paper['n_images']} F {100 * paper['fscore_0.1']:.2f}%; town {r['town_views']} views vs sgpg's {town}",
                        _yes(met)))
    lean = _load("share_lean")
    if lean:
        for r in lean["end_to_end"]:
            town = r["scene"] == "town"
            out.append(("share", f"{r['scene']} at {100 * lean['gsd_m']:g} cm: sgpg-share lean {r['variant']} "
                        f"({', '.join(lean['variants'][r['variant']])})", "<= 250 images, F >= 89.5%" if town else "-",
                        f"{r['n_images']} images ({r['n_registered']} registered) F {100 * r['fscore_0.1']:.2f}%",
                        _yes(r["n_images"] <= 250 and r["fscore_0.1"] >= 0.895) if town else "-"))
    study = _load("overlap_zhlp_2cm")
    if study:
        rows = study["rows"]
        worker_min = sum(sum(r["stage_s"].values()) for r in rows) / 60
        out.append(("speed", "zhlp 2 cm overlap study (sgpg-v1, 7 overlaps, full pipeline, 2 workers)", "< 90 min",
                    f"{len(rows)} of 7 runs, {worker_min:.0f} worker-min (about {worker_min / 2:.0f} min 2 at a time); F "
                    f"{100 * min(r['fscore']['0.1'] for r in rows):.1f}-{100 * max(r['fscore']['0.1'] for r in rows):.1f}%, "
                    f"{sum(r['n_registered'] for r in rows)} of {sum(r['n_images'] for r in rows)} images registered",
                    _yes(len(rows) == 7 and worker_min / 2 < 90)))
    dflt = _load("share_default")
    if dflt:
        rows = dflt["end_to_end"]
        for scene in ("mini", "town"):
            paper = next((r for r in rows if r["scene"] == scene and r["run"] == f"{scene}_sgpg"), None)
            share = [r for r in rows if r["scene"] == scene and r["run"] != f"{scene}_sgpg"]
            if not paper or not share:
                continue
            text = "; ".join(f"{r['n_images']} images ({r['n_registered']} registered) F {100 * r['fscore_0.1']:.2f}%"
                             for r in share)
            out.append(("share", f"{scene} at {100 * dflt['gsd_m']:g} cm: sgpg-share (the default planner) end to end",
                        "fewer images than sgpg, F within 0.5 pt",
                        f"{text} vs sgpg {paper['n_images']} F {100 * paper['fscore_0.1']:.2f}%", _yes(dflt["wins"][scene])))
    for name, key, unit in (("flight_step_mini", "timestep_s", "step {:g} s"), ("dense_scale_zhlp", "scale", "scale {:g}")):
        d = _load(name)
        if d:
            text = "; ".join(f"{unit.format(r[key])}: {r.get('wall_s', r.get('dense_s')):.0f} s, "
                             + (f"energy {r['energy_j'] / 1e3:.0f} kJ" if "energy_j" in r else f"F {100 * r['fscore_0.1']:.2f}%")
                             for r in d["rows"])
            out.append(("speed", "mini: flying 87 views" if key == "timestep_s" else "zhlp 2 cm 45-45: dense stereo",
                        "-", text, "-"))
    return out


def share_rows() -> list[tuple[str, str, str, str, str]]:
    """sgpg-share end to end against sgpg (issue 15: town <= 250 images, F >= 89.5%) and its planning ratios."""
    sh = _load("share")
    if not sh:
        return []
    out = []
    runs = {(r["scene"], r["run"].split("_", 1)[1]): r for r in sh["end_to_end"]}
    for scene in sorted({s for s, _ in runs}):
        paper, share, rnd = (runs.get((scene, k)) for k in ("sgpg", "share", "random"))
        if not (paper and share):
            continue
        text = (f"{share['n_images']} images ({share['n_registered']} registered) F {100 * share['fscore_0.1']:.2f}% vs "
                f"sgpg {paper['n_images']} F {100 * paper['fscore_0.1']:.2f}%"
                + (f", random cut to {rnd['n_images']} F {100 * rnd['fscore_0.1']:.2f}%" if rnd else ""))
        target, met = ("F within 0.5 pt of sgpg with fewer images", share["fscore_0.1"] >= paper["fscore_0.1"] - 0.005)
        if scene == "town":
            target, met = ("<= 250 images, F >= 89.5%", share["n_images"] <= 250 and share["fscore_0.1"] >= 0.895)
        out.append(("share", f"{scene} at {100 * sh['gsd_m']:g} cm: sgpg-share end to end (an earlier version: share.json "
                    "of commit 96b7488)", target, text, _yes(met)))
    plan = {(r["scene"], r["planner"]): r for r in sh["planning"]}
    for scene in sorted({s for s, _ in plan}):
        p, s = plan.get((scene, "sgpg")), plan.get((scene, "sgpg-share"))
        if p and s:
            bound = 1.3 if scene == "campus" else 1.6
            out.append(("share", f"{scene} at 2 cm: polygon + line views / coverage bound, sgpg-share (an earlier "
                        "version: commit 96b7488)", f"<= {bound}x",
                        f"{s['ratio_polygon_line']:.2f}x (sgpg {p['ratio_polygon_line']:.2f}x); all views {s['views']} vs "
                        f"{p['views']}; reconstructable {100 * s['reconstructable']:.1f}% vs {100 * p['reconstructable']:.1f}%; "
                        f"planning {s['planning_s']:.0f} s", _yes(s["ratio_polygon_line"] <= bound)))
    return out


def table() -> str:
    lines = ["| benchmark | measure | target | measured | met |", "| --- | --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in rows()]
    dates = sorted({d for p in RESULTS.glob("*.json") if (d := json.loads(p.read_text()).get("date"))})
    return "\n".join(lines) + f"\n\nResults dated {', '.join(dates)}.\n"


def main() -> None:
    readme = HERE / "README.md"
    text = readme.read_text()
    block = f"<!-- results -->\n{table()}<!-- /results -->"
    if "<!-- results -->" in text:
        text = re.sub(r"<!-- results -->.*<!-- /results -->", lambda _: block, text, flags=re.S)
    else:
        text += "\n" + block + "\n"
    readme.write_text(text)
    print(table())


if __name__ == "__main__":
    main()
