"""The planners replicated: bench/experiments/specs/planners_replicated.toml (the four planners on mini at 5 cm,
scene and flight seeds 1-5, which sgpg-share's defaults were not tuned on) or another replicated spec
(--spec town_replicated: sgpg-share against the oblique survey on town), run by the sweep machinery and
summarised by eval.experiments.replicates (means, 95% intervals, paired differences).

    python -m bench.experiments.planners_replicated [--spec NAME] [--out DIR] [--workers 2] [--finished]

`--finished` runs nothing: it summarises the spec's runs already finished in --out (a sweep cut short; the
result says how many of the spec's runs it holds). `--control RUN` (repeatable) adds a finished run folder made
otherwise, e.g. a flight of the sweep reconstructed again with another SfM camera, as a row of its own beside
the summary; `--note` says how. Writes bench/results/NAME.json.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench.common import run_spec, spec_runs, write
from eval.reconstruction.calibration import camera_label


def finished_rows(spec_name: str, out: Path) -> tuple[list[dict], int]:
    """The sweep rows of the spec's runs finished in out (with metrics.json), and how many runs the spec has."""
    from eval.experiments.sweep import flown, row
    from eval.pipeline.harness import metrics
    from sgpg.contract.paths import RunPaths
    from sgpg.contract.records import read_plan_timings

    _, runs = spec_runs(spec_name)
    rows = [row(name, cfg, {**metrics(out / name), "flown": flown(out / name),
                            "timings": read_plan_timings(RunPaths(out / name))})
            for name, cfg in runs if RunPaths(out / name).metrics_json.is_file()]
    return rows, len(runs)


def control_row(run: Path) -> dict:
    """A control run's scores and the SfM camera and lens error it was reconstructed with."""
    import json

    m = json.loads((run / "metrics.json").read_text())
    stages = json.loads((run / "stages.json").read_text()).get("stages", {}) if (run / "stages.json").is_file() else {}
    sfm = ((stages.get("reconstruct", {}).get("settings") or {}).get("sfm") or {})
    return {"run": run.name, "status": m.get("status"), "n_images": m.get("n_images"), "n_registered": m.get("n_registered"),
            "sfm_camera": camera_label(sfm), "lens_error_px": (m.get("calibration") or {}).get("reprojection_rms_px"),
            **{f"{k}_0.1": (m.get(k) or {}).get("0.1") for k in ("precision", "recall", "fscore")},
            "fscore_buildings_0.1": ((m.get("without_ground") or {}).get("fscore") or {}).get("0.1")}


def main() -> None:
    from eval.experiments.replicates import summarise

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="planners_replicated", help="a replicated spec")
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (resumable; default: a temporary folder)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--finished", action="store_true", help="summarise the runs finished in --out, run none")
    ap.add_argument("--control", action="append", type=Path, default=[], help="a finished run folder to add as a row")
    ap.add_argument("--note", default="", help="how the runs were made")
    a = ap.parse_args()
    if a.finished and a.out is None:
        ap.error("--finished needs --out")
    if a.finished:
        rows, n = finished_rows(a.spec, a.out)
        extra = {"runs_finished": len(rows), "runs_of_spec": n}
    else:
        root = a.out or Path(tempfile.mkdtemp(prefix=f"bench_{a.spec}_"))
        rows, extra = [r for _, _, r in run_spec(a.spec, root, a.workers)], {}
    if a.control:
        extra["controls"] = [control_row(r) for r in a.control]
    write(a.spec, {"spec": f"bench/experiments/specs/{a.spec}.toml", "note": a.note} | extra | summarise(rows))


if __name__ == "__main__":
    main()
