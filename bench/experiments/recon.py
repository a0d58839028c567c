"""Simulator and reconstruction speed end to end (issue 8.5): one `sgpg run` of `mini` (sgpg planner,
GSD 5 cm, the CI smoke setting) timed stage by stage, with SfM (features, matching, mapping) and
dense seconds per image, the flight's physics real-time factor and render fps, and the end-to-end
minutes. Finished run folders given with --also (e.g. a town run of `sgpg sweep`) are summarised
the same way without being re-run: a town run takes about 45 minutes on 2 cores, too long for
`make bench`.

    python -m bench.experiments.recon [--also RUN_DIR ...]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from bench.common import write
from eval.config import RunConfig
from eval.pipeline.harness import run_all
from sgpg.options import set_path


def summarise(run: Path, wall_s: float | None = None) -> dict:
    run = Path(run)
    stages = json.loads((run / "stages.json").read_text())
    stages = stages.get("stages", stages)
    recon = json.loads((run / "recon" / "summary.json").read_text())
    flight = json.loads((run / "flight" / "summary.json").read_text())
    metrics = json.loads((run / "metrics.json").read_text())
    n_img, n_reg = recon["sfm"]["n_images"], recon["sfm"]["n_registered"]
    sfm_s = recon["sfm"]["seconds"]
    dense = recon.get("dense", {})
    stage_s = {k: v["seconds"] for k, v in stages.items()}
    return {
        "run": run.name, "images": n_img, "registered": n_reg, "stage_s": stage_s,
        "end_to_end_min": (wall_s if wall_s is not None else sum(stage_s.values())) / 60.0,
        "sfm_s_per_image": {k.replace("_s", ""): v / n_img for k, v in sfm_s.items()},
        "sfm_total_s_per_image": sum(sfm_s.values()) / n_img,
        "dense_s_per_reference": dense.get("seconds", 0.0) / max(dense.get("n_references", 0), 1),
        "dense_references": dense.get("n_references"),
        "physics_rtf": flight.get("real_time_factor"), "render_fps": flight.get("render_fps"),
        "fscore_0.1": metrics.get("fscore", {}).get("0.1"),
    }


def show(s: dict) -> None:
    print(f"{s['run']:24s} {s['images']:4d} images ({s['registered']} registered): SfM {s['sfm_total_s_per_image']:.2f} s/image "
          f"({', '.join(f'{k} {v:.2f}' for k, v in s['sfm_s_per_image'].items())}), dense {s['dense_s_per_reference']:.2f} "
          f"s/reference, flight x{s['physics_rtf']:.0f} real time at {s['render_fps']:.1f} fps, "
          f"end to end {s['end_to_end_min']:.1f} min, F@0.1 {s['fscore_0.1']}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--also", nargs="*", default=[], help="finished run folders to summarise too")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "mini"
        t0 = time.perf_counter()
        run_all(out, set_path(set_path(RunConfig(), "plan.planner.geometry.gsd_m", 0.05), "plan.planner.planner", "sgpg"))
        s = summarise(out, time.perf_counter() - t0)
    rows.append(s)
    show(s)
    for d in a.also:
        s = summarise(Path(d))
        rows.append(s)
        show(s)
    write("recon", {"rows": rows, "note": "mini is run here; --also rows are summaries of finished runs"})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    rc = load("recon")
    if rc:
        for r in rc["rows"]:
            out.append(("recon", f"{r['run']}: {r['images']} images", "-",
                        f"SfM {r['sfm_total_s_per_image']:.2f} s/image, dense {r['dense_s_per_reference']:.2f} s/image, "
                        f"end to end {r['end_to_end_min']:.1f} min", "-"))
    return out


if __name__ == "__main__":
    main()
