"""Does sgpg-share (targets shared over facades, one selection over the rest) buy the same model with
fewer images? End to end against the paper's planner and against random ablation to the same count.

    python bench/bench_share.py [--scenes mini,town] [--gsd 0.05] [--out DIR] [--collect] [--lam 0.5,0.3]

For each scene: `sgpg run` with `sgpg`, with `sgpg-share`, and with `sgpg` less as many views at random
as sgpg-share saves (seed 1): a planner worth having beats the random cut. Also the planning-only
numbers of sgpg-share against sgpg at 2 cm / 53% on town, school and campus (views, polygon + line
views against the coverage bound of bench_economy, reconstructable fraction, planning seconds).
Writes bench/results/share.json and, with the oblique and nadir runs of bench/results/pareto_town.csv,
the town fronts in bench/results/pareto_town_share/ (pareto.md, pareto.csv, sweep_pareto.png).
--collect reads the end-to-end rows from the finished runs in --out (their metrics.json) instead of
running them again. --lam runs only `sgpg` and sgpg-share with its submodular selection stopped at each
given share of the unreconstructed samples (`plan.planner.submodular.lam`, 0.9 by default) and writes
bench/results/share_lam.json: how many images the selection's stop buys, and what it costs.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import RESULTS, collect_row, image_new_area, polygon_line_ratio, run_row, write  # noqa: E402

from scenes.build import write_scene  # noqa: E402
from scenes.catalog import get_spec  # noqa: E402
from sgpg.camera import get_camera  # noqa: E402
from sgpg.geometry_stage import GeometryConfig  # noqa: E402
from sgpg.planner import PlanConfig, plan  # noqa: E402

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


def pareto_rows(root: Path, scene: str = "town") -> list[dict]:
    """The town Pareto runs of bench/results/pareto_town.csv (the oblique and nadir grids, measured by
    `sgpg pareto`) with this bench's sgpg and sgpg-share runs of the scene: images, Eq. 6 and flown energy, F."""
    import csv

    rows: dict[str, dict] = {}
    src = RESULTS / f"pareto_{scene}.csv"
    if src.is_file():
        with open(src, newline="") as f:
            for r in csv.DictReader(f):
                if r["group"] not in ("sgpg", "sgpg-share"):
                    row = rows.setdefault(r["run"], {"name": r["run"], "planner": r["group"]})
                    row[r["cost"]], row[r["quality"]] = float(r["cost_value"]), float(r["quality_value"])
    for planner, run in (("sgpg", f"{scene}_sgpg"), ("sgpg-share", f"{scene}_share")):
        folder = root / run
        if (folder / "metrics.json").is_file():
            m = json.loads((folder / "metrics.json").read_text())
            plan_m = json.loads((folder / "plan.json").read_text())["metrics"]
            flown = json.loads((folder / "flight" / "summary.json").read_text())
            rows[run] = {"name": run, "planner": planner, "n_images": m["n_images"], "fscore_0.1": m["fscore"]["0.1"],
                         "energy_j": plan_m["energy_j"], "energy_flown_j": flown["energy_j"]}
    return list(rows.values())


def lam_rows(root: Path, scenes: list[str], gsd: float, lams: list[float], run) -> list[dict]:
    rows = []
    for scene in scenes:
        base = ["--scene", scene, "--gsd", str(gsd)]
        rows.append(run(root, f"{scene}_sgpg", [*base, "--planner", "sgpg"]) | {"scene": scene})
        for lam in lams:
            rows.append(run(root, f"{scene}_share_lam{lam:g}", [*base, "--planner", "sgpg-share", "--set",
                                                               f"plan.planner.submodular.lam={lam:g}"])
                        | {"scene": scene, "lam": lam})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="mini,town")
    ap.add_argument("--gsd", type=float, default=0.05)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--collect", action="store_true", help="rows from the finished runs in --out, nothing re-run")
    ap.add_argument("--lam", default=None, help="only the selection-stop study at these lambdas (comma-separated)")
    args = ap.parse_args()
    if args.collect and not args.out:
        ap.error("--collect needs --out")
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_share_"))
    rows = []
    run = collect_row if args.collect else run_row
    if args.lam:
        lams = [float(x) for x in args.lam.split(",")]
        write("share_lam", {"gsd_m": args.gsd, "end_to_end": lam_rows(root, args.scenes.split(","), args.gsd, lams, run)})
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
    from eval.pareto import write as write_pareto

    out = RESULTS / "pareto_town_share"
    out.mkdir(parents=True, exist_ok=True)
    fronts = pareto_rows(root)
    write_pareto(out, fronts)
    write("share", {"gsd_m": args.gsd, "end_to_end": rows, "pareto_town": fronts, "planning": planning_rows(root)})


if __name__ == "__main__":
    main()
