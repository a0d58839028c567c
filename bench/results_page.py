"""Write docs/RESULTS.md from the stored results in bench/results/ (nothing here measures anything, and
no figure on the page is typed by hand): the benchmark table (bench.summary), the paper's overlap study
at 2 cm on zhlp, the four planners replicated on mini, and the town sweep's Pareto fronts. `make bench` runs it after the benchmarks;
tests/test_docs.py fails when the page and the stored results disagree.

    python -m bench.results_page
"""

from __future__ import annotations

import csv
import json

from bench import summary
from bench.experiments import sweep_repeat
from bench.common import RESULTS, ROOT

PAGE = ROOT / "docs" / "RESULTS.md"
# The paper's Table 2 (its virtual zhlp scene; the paper does not state the study's GSD), quoted: overlap -> images,
# reconstructable %, precision and recall at 0.1 m % (None where its aerial triangulation failed). No F-score.
PAPER_TABLE2 = {"45-45": (66, 64.8, None, None), "53-53": (76, 94.4, 93.50, 79.54), "56-56": (79, 96.8, 94.51, 80.53),
                "60-60": (86, 99.1, 93.76, 81.07), "66-66": (97, 99.6, 94.33, 81.18), "66-33": (80, 89.0, 92.01, 78.28),
                "66-8": (59, 73.7, None, None)}


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


def overlap_section() -> list[str]:
    p = RESULTS / "overlap_zhlp_2cm.json"
    if not p.is_file():
        return ["The zhlp overlap study has not been run (`sgpg sweep --scene zhlp --overlap ...`)."]
    d = json.loads(p.read_text())
    out = ["| overlap | images | registered | reconstructable % | precision 0.1 m % | recall 0.1 m % | F-score 0.1 m % | "
           "paper: images / reconstructable % / precision / recall |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    ratios = [r["n_images"] / PAPER_TABLE2[r["overlap"]][0] for r in d["rows"] if r["overlap"] in PAPER_TABLE2]
    for r in d["rows"]:
        n, rec, prec, recall = PAPER_TABLE2.get(r["overlap"], (None, None, None, None))
        paper = f"{n} / {rec} / " + (f"{prec:.2f} / {recall:.2f}" if prec is not None else "AT failed")
        out.append(f"| {r['overlap']} | {r['n_images']} | {r['n_registered']} | {_pct(r['reconstructable'])} | "
                   f"{_pct(r['precision']['0.1'])} | {_pct(r['recall']['0.1'])} | {_pct(r['fscore']['0.1'])} | {paper} |")
    return out + ["", f"Command: `{d['command']}`. {d.get('note', '')}".rstrip(),
                  f"The simulated camera is {d.get('camera', 'p4rtk_sim')} (1024 px wide), so these flights have "
                  f"{min(ratios):.1f}-{max(ratios):.1f} times the paper's images (the paper does not state its "
                  "GSD; the real camera's plans with the paper's counts are in the next section)."]


def paper_geometry_section() -> list[str]:
    """Plans of the seven overlaps at the real camera and several GSDs beside the paper's image counts."""
    p = RESULTS / "paper_geometry.json"
    if not p.is_file():
        return ["bench/results/paper_geometry.json is missing (`python -m bench.experiments.paper_geometry`)."]
    d = json.loads(p.read_text())
    head = " | ".join(d["overlaps"])
    out = [f"| camera, GSD (distance), proxy | {head} | x from 45-45 to 66-66 | rank correlation with the paper's counts | "
           "reconstructable % |", "| --- " * (len(d["overlaps"]) + 4) + "|",
           f"| the paper | {' | '.join(str(d['paper'][o][0]) for o in d['overlaps'])} | {d['paper_growth_45_to_66']:.2f} | "
           f"- | {min(v[1] for v in d['paper'].values())}-{max(v[1] for v in d['paper'].values())} |"]
    for s in d["settings"]:
        lo, hi = s["reconstructable_range"]
        out.append(f"| {s['camera']}, {100 * s['gsd_m']:.1f} cm ({s['distance_m']:.0f} m), {s['proxy']} | "
                   f"{' | '.join(str(n) for n in s['images'])} | {s['growth_45_to_66']:.2f} | {s['spearman_images']:+.2f} | "
                   f"{100 * lo:.1f}-{100 * hi:.1f} |")
    c = d["closest"]
    return out + ["", "zhlp (scene seed 0, 80 x 70 m) planned by sgpg-v1 (polygon and line views, as the paper's "
                  "study); plans only (`python -m bench.experiments.paper_geometry`). The paper states neither Table 2's "
                  f"GSD nor its proxy. Closest to its counts (mean |log ratio| {c['log_count_error']:.2f}): the real "
                  f"camera at {100 * c['gsd_m']:.1f} cm on the {c['proxy']} proxy."]


def paper_real_section() -> list[str]:
    """The seven overlaps flown at the real camera (bench/results/paper_real.json) beside the paper's Table 2."""
    p = RESULTS / "paper_real.json"
    if not p.is_file():
        return ["bench/results/paper_real.json is missing (`python -m bench.experiments.paper_real RUNS/*`)."]
    d = json.loads(p.read_text())
    out = ["| overlap | seed | surfaces | SfM camera | images | registered | F 0.1 m % | precision / recall % | recall "
           "ground / wall / roof % | lens error px RMS (unrotated) | s a photograph: fly / reconstruct | paper: images / precision / "
           "recall |", "| --- " * 12 + "|"]
    for r in sorted(d["rows"], key=lambda r: (r["surfaces"], r["scene_seed"], list(PAPER_TABLE2).index(r["overlap"]))):
        n, _, prec, recall = PAPER_TABLE2.get(r["overlap"], (None, None, None, None))
        ok = r["status"] == "ok"
        by = r["recall_by_class_0.1"]
        per = r["stage_s_per_image"]
        cal, unrot = r.get("calibration_rms_px"), r.get("calibration_unrotated_rms_px")
        cal = "-" if cal is None else f"{cal:.1f}" + ("" if unrot is None else f" ({unrot:.1f})")
        paint = "" if r.get("paint_contrast") is None else f", paint {r['paint_contrast']:g}"
        out.append(f"| {r['overlap']} | {r['scene_seed']} | {r['surfaces']}{paint} | {r.get('sfm_camera')} | {r['n_images']} | "
                   f"{r['n_registered']} | "
                   f"{_pct(r['fscore_0.1']) if ok else r['status']} | {_pct(r['precision_0.1'])} / "
                   f"{_pct(r['recall_0.1'])} | {' / '.join(_pct(by.get(k)) for k in ('ground', 'wall', 'roof'))} | "
                   f"{cal} | {per.get('fly', 0):.1f} / {per.get('reconstruct', 0):.1f} | "
                   f"{n} / " + (f"{prec:.2f} / {recall:.2f}" if prec is not None else "AT failed") + " |")
    said = []
    for c in d.get("calibration", []):
        rho = c["spearman_with_paper"]
        fails = c["paper_failures_reproduced"]
        paint = "" if c.get("paint_contrast") is None else f" (paint contrast {c['paint_contrast']:g})"
        said.append(f"{c['surfaces']} surfaces{paint}, SfM camera {c.get('sfm_camera')}: rank correlation of F with the "
                    "paper's "
                    + ("not computed (not every overlap has a run)" if rho is None else f"{rho:+.2f} (target +0.70)")
                    + "; the paper's failures reproduced: "
                    + ", ".join(f"{o} {'yes' if all(v) else 'no'}" for o, v in fails.items()))
    return out + ["", "zhlp, box proxy, 1.5 cm, sgpg-v1, the Phantom 4 RTK at 4864 x 3648 through its published lens "
                  "(p4rtk_2018), on the surfaces given (paint: `--paint-contrast`), reconstructed with the SfM camera given (OPENCV self-calibrates, BROWN fits k3 too, "
                  "FACTORY holds the factory lens, the true one unless told it is off, FACTORY_REFINED adjusts its focal "
                  "length and principal point on the model); lens error: how far a pixel's true ray lands from the pixel "
                  "through the solved camera, RMS, in brackets what is left after the rotation that best removes it (a "
                  "principal point off is mostly a turned camera, which the poses absorb); the spec bench/experiments/specs/paper_real.toml. "
                  + " ".join(dict.fromkeys(r.get("note") or d.get("note", "") for r in d["rows"])).strip(), "",
                  *[f"- {x}" for x in said]]


def repeat_section(name: str = "paper_ray") -> list[str]:
    """One sweep run twice (bench.experiments.sweep_repeat): per run, the same plan and photographs, and F each time."""
    p = RESULTS / f"{name}.json"
    if not p.is_file():
        return []
    d = json.loads(p.read_text())
    out = ["| run | plan the same | photographs the same | registered: first / second | F 0.1 m %: first / second | "
           "difference pt |", "| --- " * 6 + "|"]
    for r in d["rows"]:
        a, b, diff = r["first"], r["second"], r["fscore_difference"]
        out.append(f"| {r['run']} | {'yes' if r['plan_identical'] else 'no'} | "
                   f"{'yes' if r['photographs_identical'] else 'no'} | {a['n_registered'] or '-'} / {b['n_registered'] or '-'} | "
                   f"{_pct(a['fscore'])} / {_pct(b['fscore'])} | {'-' if diff is None else f'{100 * diff:+.1f}'} |")
    s, wall = d["fscore_difference_on_identical_photographs"], d["wall_s"]
    said = [f"First `{d['first']}`, second `{d['second']}`. {d.get('note', '')}".rstrip()]
    if s.get("n", 0) >= 2:
        said.append(f"On the {s['n']} runs whose photographs are the same, the second's F less the first's: mean "
                    f"{100 * s['mean']:+.2f} pt, sd {100 * s['sd']:.2f} pt, largest {100 * s['max_abs']:.2f} pt: the "
                    f"reconstruction's own noise, about {100 * s['one_run_sd']:.2f} pt (sd) on one run.")
    if wall.get("first") and wall.get("second") and sweep_repeat.complete(d):
        said.append(f"Wall clock: {wall['first'] / 60:.0f} min first, {wall['second'] / 60:.0f} min second"
                    + ("." if d.get("wall_comparable", True) else " (shared machine: not a speed figure)."))
    return [f"## {d.get('title', 'One sweep run twice')}", "", *out, "", " ".join(said), ""]


def pareto_section(name: str = "pareto_town") -> list[str]:
    p = RESULTS / f"{name}.csv"
    if not p.is_file():
        return [f"bench/results/{name}.csv is missing."]
    rows = [r for r in csv.DictReader(open(p)) if r["cost"] == "n_images" and r["quality"] == "fscore_0.1"]
    out = ["| planner | run | images | F-score 0.1 m % | on the front |", "| --- | --- | --- | --- | --- |"]
    for r in sorted(rows, key=lambda r: (r["group"], float(r["cost_value"]))):
        out.append(f"| {r['group']} | {r['run']} | {float(r['cost_value']):.0f} | {_pct(float(r['quality_value']))} | "
                   f"{'yes' if r['on_front'] == 'True' else 'no'} |")
    return out


def replicated_section(name: str = "planners_replicated") -> list[str]:
    from eval.experiments.replicates import markdown

    p = RESULTS / f"{name}.json"
    if not p.is_file():
        return [f"bench/results/{name}.json is missing."]
    d = json.loads(p.read_text())
    table = markdown(d).splitlines()[1:]                   # its own title line is this section's heading
    command = "planners_replicated" + ("" if name == "planners_replicated" else f" --spec {name}")
    cut = (f" Cut short: {d['runs_finished']} of the spec's {d['runs_of_spec']} runs finished (`--finished`)."
           if "runs_finished" in d else "")
    controls = ["", "| control run | SfM camera | status | images | registered | F 0.1 m % | precision / recall % | "
                "lens error px RMS |", "| --- " * 8 + "|"] if d.get("controls") else []
    for r in d.get("controls", []):
        lens = "-" if r["lens_error_px"] is None else f"{r['lens_error_px']:.1f}"
        controls.append(f"| {r['run']} | {r['sfm_camera']} | {r['status']} | {r['n_images']} | {r['n_registered']} | "
                        f"{_pct(r['fscore_0.1'])} | {_pct(r['precision_0.1'])} / {_pct(r['recall_0.1'])} | {lens} |")
    return [*table, *controls, "", f"Spec: `{d['spec']}` (`python -m bench.experiments.{command}`), run {d['date']}. Scene "
            "seed k is flown with flight seed k; each configuration flies the same seeds, so the differences are paired."
            + cut + (f" {d['note']}" if d.get("note") else "")]


REPLICATED_EXTRA = {   # further replicated specs, each with its section once its result exists
    "town_replicated": "sgpg-share and the oblique survey on town at 8 cm, replicated over five scene and flight seeds",
    "surfaces_replicated": "The surface profiles on mini at 5 cm (sgpg-share), replicated over three scene and flight "
                           "seeds (the profiles not yet calibrated)",
    "georef_replicated": "A vertical RTK bias on every sortie (0, 5, 10 cm), mini at 5 cm, replicated over five scene and "
                         "flight seeds",
    "lever_arm_replicated": "An uncorrected camera-antenna lever arm (20 cm), mini at 5 cm, replicated over five scene "
                            "and flight seeds",
    "georef_gcp_replicated": "Ground control against a 10 cm vertical RTK bias, mini at 5 cm, replicated over five "
                             "scene and flight seeds",
    "table7_real": "The paper's Table 7 at the real camera: sgpg-share against the oblique survey on town at nearly "
                   "equal images (the spec: three scene and flight seeds, paired)",
}


def _replicated_extra() -> list[str]:
    return [line for name, title in REPLICATED_EXTRA.items() if (RESULTS / f"{name}.json").is_file()
            for line in (f"## {title}", "", *replicated_section(name), "")]


def page() -> str:
    parts = ["# Results", "",
             "Generated by `python -m bench.results_page` from the stored results in `bench/results/`; no figure here is "
             "typed by hand (the paper's own figures are quoted from its tables). These are single runs unless a row says "
             "otherwise: a difference within the run-to-run spread of F across scene and flight seeds decides nothing. "
             "How each was measured (machine, command) is in its JSON file.", "",
             "## Benchmarks", "", summary.table().rstrip(), "",
             "## The paper's overlap study (Table 2): zhlp at 2 cm", "", *overlap_section(), "",
             "## The paper's overlap study at the real camera: image counts of the plans", "",
             *paper_geometry_section(), "",
             "## The paper's overlap study at the real camera, flown", "", *paper_real_section(), "",
             "## The four planners on mini at 5 cm, replicated over five scene and flight seeds", "",
             *replicated_section(), "",
             *repeat_section(),
             *_replicated_extra(),
             "## Planners on town at 5 cm: F-score against images (Pareto fronts)", "", *pareto_section(),
             "", "Single runs (scene and flight seed 0). The oblique runs are of the grid's earlier layout, all five "
             "directions shot from the nadir stations (before commit 72bc273): the obliques at the border looked half "
             "outside the site; the grid now flies each oblique direction moved back by the oblique offset, as a survey "
             "does. They have not been flown again.", ""]
    return "\n".join(parts)


def main() -> None:
    PAGE.write_text(page())
    print(f"wrote {PAGE}")


if __name__ == "__main__":
    main()
