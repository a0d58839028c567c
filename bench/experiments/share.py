"""Does sgpg-share (targets shared over facades, one selection over the rest) buy the same model with
fewer images? End to end against the paper's planner and against random ablation to the same count.

    python -m bench.experiments.share [--scenes mini,town] [--gsd 0.05] [--out DIR] [--collect] [--lam] [--variants]
        [--default] [--lean] [--workers 2]

For each scene: `sgpg run` with `sgpg`, with `sgpg-share`, and with `sgpg` less as many views at random
as sgpg-share saves (seed 1): a planner worth having beats the random cut. Also the planning-only
numbers of sgpg-share against sgpg at 2 cm / 53% on town, school and campus (views, polygon + line
views against the coverage bound of bench_economy, reconstructable fraction, planning seconds).
Writes bench/results/share.json and, with the oblique and nadir runs of bench/results/pareto_town.csv,
the town fronts in bench/results/pareto_town_share/ (pareto.md, pareto.csv, sweep_pareto.png).
--collect reads the end-to-end rows from the finished runs in --out (their metrics.json) instead of
running them again. --lam runs only the spec bench/experiments/specs/share_lam.toml: sgpg-share with its submodular selection
stopped at each share of the unreconstructed samples, beside `sgpg` (`plan.planner.submodular.lam`, 0.9 by default; sgpg-share has its
own since, `plan.planner.share.lam`) and writes bench/results/share_lam.json: how many images the selection's
stop buys, and what it costs. --variants runs `sgpg` and the sgpg-share variants of VARIANTS (its options for
registration and dense stereo) end to end on the first scene and plans each on town, and writes
bench/results/share_variants.json. --default runs the rule that made sgpg-share the default planner, the spec
bench/experiments/specs/share_default.toml (fewer images than `sgpg` on mini and town at 5 cm, F-score at 0.1 m
at most 0.5 pt lower; mini flown twice), and writes bench/results/share_default.json. --lean runs the LEAN settings of sgpg-share (fewer partners and an earlier
stop of its selection) end to end on mini and town and plans them at 2 cm on town and school, and writes
bench/results/share_lean.json and the town fronts with those runs in bench/results/pareto_town_lean/.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from bench.common import (
    RESULTS,
    collect_row,
    image_new_area,
    planner_config,
    polygon_line_ratio,
    run_row,
    run_spec,
    single,
    write,
    yes,
)
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.geometry.camera import get_camera
from sgpg.plan.planner import PlanConfig, plan
from sgpg.primitives.candidates import GeometryConfig

PLAN_SCENES = ("town", "school", "campus")


def planning_rows(root: Path, gsd: float = 0.02, overlap: float = 0.53) -> list[dict]:
    cell = image_new_area(get_camera("p4rtk_sim"), gsd, overlap)
    rows = []
    for name in PLAN_SCENES:
        scene = root / "scenes" / name
        if not (scene / "scene.json").is_file():
            write_scene(get_spec(name), scene)
        for planner in ("sgpg", "sgpg-share"):
            t0 = time.perf_counter()
            r = plan(scene, PlanConfig(GeometryConfig(gsd, overlap, overlap), planner=planner))
            seconds = time.perf_counter() - t0
            rows.append({"scene": name, "planner": planner, "gsd_m": gsd, "views": r.metrics["n_viewpoints"],
                         "by_kind": r.plan["diagnostics"]["n_by_primitive"], "ratio_polygon_line": polygon_line_ratio(r, cell),
                         "reconstructable": r.metrics["reconstructable_fraction"], "planning_s": seconds,
                         "share": r.plan["diagnostics"].get("share")})
            print(rows[-1], flush=True)
    return rows


def pareto_rows(root: Path, scene: str = "town", more: tuple[str, ...] = ()) -> list[dict]:
    """The town Pareto runs of bench/results/pareto_town.csv (the oblique and nadir grids, measured by
    `sgpg pareto`) with this bench's sgpg and sgpg-share runs of the scene (and the sgpg-share runs named in
    `more`): images, Eq. 6 and flown energy, F."""
    import csv

    rows: dict[str, dict] = {}
    src = RESULTS / f"pareto_{scene}.csv"
    if src.is_file():
        with open(src, newline="") as f:
            for r in csv.DictReader(f):
                if r["group"] not in ("sgpg", "sgpg-share"):
                    row = rows.setdefault(r["run"], {"name": r["run"], "planner": r["group"]})
                    row[r["cost"]], row[r["quality"]] = float(r["cost_value"]), float(r["quality_value"])
    for planner, run in (("sgpg", f"{scene}_sgpg"), ("sgpg-share", f"{scene}_share"), *(("sgpg-share", r) for r in more)):
        folder = root / run
        if (folder / "metrics.json").is_file():
            m = json.loads((folder / "metrics.json").read_text())
            plan_m = json.loads((folder / "plan.json").read_text())["metrics"]
            flown = json.loads((folder / "flight" / "summary.json").read_text())
            rows[run] = {"name": run, "planner": planner, "n_images": m["n_images"], "fscore_0.1": m["fscore"]["0.1"],
                         "energy_j": plan_m["energy_j"], "energy_flown_j": flown["energy_j"]}
    return list(rows.values())


def _spec_rows(spec: str, root: Path, workers: int) -> list[dict]:
    """The rows of an experiment spec run by the sweep machinery (resumable), each with its scene's name."""
    return [collect_row(folder.parent, folder.name, [name]) | {"scene": Path(str(row["scene"])).name, "row": row}
            for name, folder, row in run_spec(spec, root, workers)]


def lam_rows(root: Path, workers: int) -> list[dict]:
    """bench/experiments/specs/share_lam.toml (sgpg-share's selection stop), with sgpg of share_default beside it."""
    rows = [r | {"run": f"{r['scene']}_sgpg"} for r in _spec_rows("share_default", root / "default", workers)
            if r["row"]["planner"] == "sgpg" and r["scene"] == "mini"]
    for r in _spec_rows("share_lam", root / "lam", workers):
        lam = float(r["row"]["plan.planner.share.lam"])
        rows.append(r | {"run": f"{r['scene']}_share_lam{lam:g}", "lam": lam})
    return [{k: v for k, v in r.items() if k != "row"} for r in rows]


# sgpg-share's options that bear on registration and dense stereo (plan.planner.share.* / prune.*), end to end;
# the first seven were measured before level_partners existed (it is 0 there: those plans as they were)
L0 = "share.level_partners=0"
VARIANTS = {
    "share": [L0],
    "links2": [L0, "share.links=2"],
    "links2_p3": [L0, "share.links=2", "share.min_partners=3"],
    "links2_p3_lam0.5": [L0, "share.links=2", "share.min_partners=3", "share.lam=0.5"],
    "links2_forward0.4": [L0, "share.links=2", "prune.max_forward=0.4"],
    "links2_early": [L0, "share.links=2", "share.early_partners=true"],
    "links2_p3_shared": [L0, "share.links=2", "share.min_partners=3", "share.shared_partners=true"],
    "level_p3": [],                                  # today's defaults: three partners for views near level
}


# fewer images: one turned view serves every lonely view it can (shared_partners) and the one selection stops
# at 30% of the samples the facade views leave unreconstructed (share.lam, 0.9 by default); with l2 the views
# near level want 2 partners instead of 3
LEAN = {"sl03": ["share.shared_partners=true", "share.lam=0.3"],
        "sl03l2": ["share.shared_partners=true", "share.lam=0.3", "share.level_partners=2"]}


def lean_rows(root: Path, gsd: float, run) -> dict:
    """The LEAN settings of sgpg-share end to end on mini and town, with their plans' view counts and, at
    2 cm / 53% on town and school, polygon + line views against the coverage bound (planning only)."""
    rows, planning = [], []
    cell = image_new_area(get_camera("p4rtk_sim"), 0.02, 0.53)
    for scene in ("mini", "town"):
        for name, sets in LEAN.items():
            args = ["--scene", scene, "--gsd", str(gsd), "--planner", "sgpg-share",
                    *[a for x in sets for a in ("--set", f"plan.planner.{x}")]]
            rows.append(run(root, f"{scene}_{name}", args) | {"scene": scene, "variant": name})
    for scene in ("town", "school"):
        folder = root / "scenes" / scene
        if not (folder / "scene.json").is_file():
            write_scene(get_spec(scene), folder)
        for name, sets in {"default": [], **LEAN}.items():
            r = plan(folder, planner_config("sgpg-share", 0.02, sets))
            planning.append({"scene": scene, "variant": name, "gsd_m": 0.02, "views": r.metrics["n_viewpoints"],
                             "by_kind": r.plan["diagnostics"]["n_by_primitive"],
                             "ratio_polygon_line": polygon_line_ratio(r, cell),
                             "reconstructable": r.metrics["reconstructable_fraction"]})
            print(planning[-1], flush=True)
    return {"variants": LEAN, "end_to_end": rows, "planning": planning}


def default_rows(root: Path, workers: int, run) -> dict:
    """The rule for the default planner: bench/experiments/specs/share_default.toml (sgpg and sgpg-share end to
    end on mini and town), and sgpg-share's mini plan flown again with flight seed 1; sgpg-share wins if it
    flies fewer images on both scenes with F at 0.1 m at most 0.5 pt below sgpg's."""
    spec_rows = _spec_rows("share_default", root, workers)
    by = {(r["scene"], r["row"]["planner"]): r for r in spec_rows}
    gsd = float(spec_rows[0]["row"]["gsd_m"])
    rows, verdict = [], {}
    for scene in sorted({s for s, _ in by}, key=["mini", "town"].index):
        paper = by[(scene, "sgpg")] | {"run": f"{scene}_sgpg"}
        share = [by[(scene, "sgpg-share")] | {"run": f"{scene}_share"}]
        if scene == "mini":
            share.append(run(root, f"{scene}_share_fs1", ["--scene", scene, "--gsd", str(gsd), "--planner",
                                                          "sgpg-share", "--flight-seed", "1"]) | {"scene": scene})
        rows += [paper, *share]
        verdict[scene] = all(r["n_images"] is not None and paper["n_images"] is not None
                             and r["n_images"] < paper["n_images"] and r["fscore_0.1"] >= paper["fscore_0.1"] - 0.005
                             for r in share)
    rows = [{k: v for k, v in r.items() if k != "row"} for r in rows]
    return {"gsd_m": gsd, "end_to_end": rows, "wins": verdict, "new_default": all(verdict.values())}


def variant_rows(root: Path, scene: str, gsd: float, run) -> list[dict]:
    """`sgpg` and each sgpg-share variant end to end on scene, with its plan's view count on town (planning only)."""
    base = ["--scene", scene, "--gsd", str(gsd)]
    rows = [run(root, f"{scene}_sgpg", [*base, "--planner", "sgpg"]) | {"scene": scene, "variant": "sgpg"}]
    town = root / "scenes" / "town"
    if not (town / "scene.json").is_file():
        write_scene(get_spec("town"), town)
    for name, sets in VARIANTS.items():
        args = [*base, "--planner", "sgpg-share", *[a for x in sets for a in ("--set", f"plan.planner.{x}")]]
        town_views = plan(town, planner_config("sgpg-share", gsd, sets)).metrics["n_viewpoints"]
        rows.append(run(root, f"{scene}_{name}", args) | {"scene": scene, "variant": name, "town_views": town_views})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="mini,town")
    ap.add_argument("--gsd", type=float, default=0.05)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--collect", action="store_true", help="rows from the finished runs in --out, nothing re-run")
    ap.add_argument("--lam", action="store_true", help="only the selection-stop study (specs/share_lam.toml)")
    ap.add_argument("--workers", type=int, default=2, help="parallel runs of the spec-made studies")
    ap.add_argument("--variants", action="store_true", help="only sgpg and the sgpg-share variants (VARIANTS) on the "
                    "first scene, with each plan's view count on town")
    ap.add_argument("--lean", action="store_true", help="only the LEAN settings of sgpg-share on mini and town "
                    "(writes bench/results/share_lean.json)")
    ap.add_argument("--default", action="store_true", help="only the rule for the default planner: sgpg and "
                    "sgpg-share on mini and town (writes bench/results/share_default.json)")
    args = ap.parse_args()
    if args.collect and not args.out:
        ap.error("--collect needs --out")
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_share_"))
    rows = []
    run = collect_row if args.collect else run_row
    if args.default:
        write("share_default", {"spec": "bench/experiments/specs/share_default.toml",
                                **default_rows(root, args.workers, run)})
        return
    if args.lean:
        lean = lean_rows(root, args.gsd, run)
        from eval.experiments.pareto import write as write_pareto

        out = RESULTS / "pareto_town_lean"            # the fronts with the lean runs beside the default's (town_share)
        out.mkdir(parents=True, exist_ok=True)
        fronts = pareto_rows(root, more=tuple(f"town_{name}" for name in LEAN))
        write_pareto(out, fronts)
        write("share_lean", {"gsd_m": args.gsd, **lean, "pareto_town": fronts})
        return
    if args.variants:
        scene = args.scenes.split(",")[0]
        write("share_variants", {"gsd_m": args.gsd, "variants": VARIANTS, "end_to_end": variant_rows(root, scene, args.gsd, run)})
        return
    if args.lam:
        write("share_lam", {"gsd_m": 0.05, "spec": "bench/experiments/specs/share_lam.toml",
                            "end_to_end": lam_rows(root, args.workers)})
        return
    for scene in args.scenes.split(","):
        base = ["--scene", scene, "--gsd", str(args.gsd)]
        paper = run(root, f"{scene}_sgpg", [*base, "--planner", "sgpg"])
        share = run(root, f"{scene}_share", [*base, "--planner", "sgpg-share"])
        rows += [paper | {"scene": scene}, share | {"scene": scene}]
        if paper["n_images"] and share["n_images"] and share["n_images"] < paper["n_images"]:
            cut = round(1 - share["n_images"] / paper["n_images"], 4)
            rnd = run(root, f"{scene}_random", [*base, "--planner", "sgpg", "--ablate-views", str(cut),
                                                    "--ablate-seed", "1"])
            rows.append(rnd | {"scene": scene, "ablated": cut})
    from eval.experiments.pareto import write as write_pareto

    out = RESULTS / "pareto_town_share"
    out.mkdir(parents=True, exist_ok=True)
    fronts = pareto_rows(root)
    write_pareto(out, fronts)
    write("share", {"gsd_m": args.gsd, "end_to_end": rows, "pareto_town": fronts, "planning": planning_rows(root)})


def _share_json_rows(sh: dict) -> list[tuple[str, str, str, str, str]]:
    """share.json (an earlier sgpg-share, commit 96b7488): end to end against sgpg, and its planning ratios."""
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
                    "of commit 96b7488)", target, text, yes(met) if scene == "town" else single(met)))
    plan = {(r["scene"], r["planner"]): r for r in sh["planning"]}
    for scene in sorted({s for s, _ in plan}):
        p, s = plan.get((scene, "sgpg")), plan.get((scene, "sgpg-share"))
        if p and s:
            bound = 1.3 if scene == "campus" else 1.6
            out.append(("share", f"{scene} at 2 cm: polygon + line views / coverage bound, sgpg-share (an earlier "
                        "version: commit 96b7488)", f"<= {bound}x",
                        f"{s['ratio_polygon_line']:.2f}x (sgpg {p['ratio_polygon_line']:.2f}x); all views {s['views']} vs "
                        f"{p['views']}; reconstructable {100 * s['reconstructable']:.1f}% vs {100 * p['reconstructable']:.1f}%; "
                        f"planning {s['planning_s']:.0f} s", yes(s["ratio_polygon_line"] <= bound)))
    return out


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    sh = load("share")
    if sh:
        out += _share_json_rows(sh)
    lam = load("share_lam")
    if lam:
        for r in lam["end_to_end"]:
            if "lam" in r:
                town = r["scene"] == "town"
                met = (r["n_images"] <= 250 and r["fscore_0.1"] >= 0.895) if town else None
                out.append(("share", f"{r['scene']} at {100 * lam['gsd_m']:g} cm: sgpg-share, lam {r['lam']:g}",
                            "<= 250 images, F >= 89.5%" if town else "-",
                            f"{r['n_images']} images ({r['n_registered']} registered) F {100 * r['fscore_0.1']:.2f}%",
                            yes(met)))
    var = load("share_variants")
    if var:
        rows = {r["variant"]: r for r in var["end_to_end"]}
        paper = rows.get("sgpg")
        town = next((r["n_images"] for r in (load("share") or {}).get("end_to_end", []) if r["run"] == "town_sgpg"), None)
        for name, r in rows.items():
            if name == "sgpg" or not paper or town is None:
                continue
            met = (r["n_images"] < paper["n_images"] and r["fscore_0.1"] >= paper["fscore_0.1"] - 0.005
                   and r["town_views"] < town)
            out.append(("share", f"mini at {100 * var['gsd_m']:g} cm: sgpg-share {name}",
                        "fewer images than sgpg on mini and town, F within 0.5 pt",
                        f"{r['n_images']} images ({r['n_registered']} registered) F {100 * r['fscore_0.1']:.2f}% vs sgpg "
                        f"{paper['n_images']} F {100 * paper['fscore_0.1']:.2f}%; town {r['town_views']} views vs sgpg's {town}",
                        single(met)))
    lean = load("share_lean")
    if lean:
        for r in lean["end_to_end"]:
            town = r["scene"] == "town"
            out.append(("share", f"{r['scene']} at {100 * lean['gsd_m']:g} cm: sgpg-share lean {r['variant']} "
                        f"({', '.join(lean['variants'][r['variant']])})", "<= 250 images, F >= 89.5%" if town else "-",
                        f"{r['n_images']} images ({r['n_registered']} registered) F {100 * r['fscore_0.1']:.2f}%",
                        yes(r["n_images"] <= 250 and r["fscore_0.1"] >= 0.895) if town else "-"))
    dflt = load("share_default")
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
                        f"{text} vs sgpg {paper['n_images']} F {100 * paper['fscore_0.1']:.2f}%", single(dflt["wins"][scene])))
    return out

if __name__ == "__main__":
    main()
