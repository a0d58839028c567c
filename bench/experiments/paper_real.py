"""The paper's overlap study at the real camera, flown (issue 30, items 3 and 4): zhlp runs of sgpg-v1 with
the real Phantom 4 RTK (4864 x 3648) through its published lens (p4rtk_2018), self-calibrated by SfM (OPENCV), on
a surface profile; what each stage costs per photograph, and the score beside the paper's Table 2 row.

    sgpg run --out RUNS/real_45-45 --scene zhlp --planner sgpg-v1 --gsd 0.02 --overlap 45-45 --camera p4rtk \\
        --lens p4rtk_2018 --sfm-camera OPENCV --surfaces default
    python -m bench.experiments.paper_real RUNS/real_45-45 [RUNS/real_66-66 ...]

Reads the run folders (stages.json, flight/summary.json, recon/summary.json, metrics.json); measures nothing
itself. Writes bench/results/paper_real.json. Single runs (scene and flight seed 0): a cost and feasibility
measurement, not the replicated calibration item 3 asks for.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bench.common import write

PAPER = {"45-45": (66, None), "53-53": (76, (93.50, 79.54)), "56-56": (79, (94.51, 80.53)),
         "60-60": (86, (93.76, 81.07)), "66-66": (97, (94.33, 81.18)), "66-33": (80, (92.01, 78.28)),
         "66-8": (59, None)}         # Table 2: images, (precision, recall) at 0.1 m in %, None: AT failed


def _json(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def _overlap(plan: dict) -> str:
    f, s = (round(100 * v) for v in plan["overlap"]) if isinstance(plan["overlap"], list) else \
        (round(100 * plan["overlap"]["forward"]), round(100 * plan["overlap"]["side"]))
    return f"{f}-{s}"


def row(run: Path) -> dict:
    stages = _json(run / "stages.json").get("stages", {})
    flight, recon, m = _json(run / "flight" / "summary.json"), _json(run / "recon" / "summary.json"), \
        _json(run / "metrics.json")
    plan = _json(run / "plan.json")
    n = flight.get("captures") or len(plan.get("viewpoints", [])) or 1
    sfm = recon.get("sfm") or {}
    seconds = {k: v.get("seconds") for k, v in stages.items()}
    steps = {**(sfm.get("seconds") or {}), "dense_s": (recon.get("dense") or {}).get("seconds")}
    ov = _overlap(plan)
    cal = sfm.get("calibration") or {}
    return {"run": run.name, "scene_seed": (stages.get("scene", {}).get("settings") or {}).get("seed"), "overlap": ov, "camera": plan.get("camera", {}).get("name"), "gsd_m": plan.get("gsd_m"),
            "proxy": plan.get("proxy"),
            "surfaces": (stages.get("scene", {}).get("settings") or {}).get("surfaces"),
            "n_images": m.get("n_images", n), "n_registered": m.get("n_registered"),
            **{f"{k}_0.1": (m.get(k) or {}).get("0.1") for k in ("precision", "recall", "fscore")},
            "fscore_buildings_0.1": ((m.get("without_ground") or {}).get("fscore") or {}).get("0.1"),
            "recall_by_class_0.1": {k: (v.get("recall") or {}).get("0.1") for k, v in (m.get("by_class") or {}).items()},
            "calibration_rms_px": cal.get("reprojection_rms_px"),
            "n_dense_references": (recon.get("dense") or {}).get("n_references"), "stage_s": seconds,
            "stage_s_per_image": {k: v / n for k, v in seconds.items() if v is not None},
            "reconstruct_steps_s": steps, "paper_images": PAPER.get(ov, (None, None))[0],
            "paper_precision_recall": PAPER.get(ov, (None, None))[1]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    a = ap.parse_args()
    write("paper_real", {"runs": [str(r) for r in a.runs], "rows": [row(r) for r in a.runs]})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    d = load("paper_real")
    if not d:
        return []
    out = []
    for r in d["rows"]:
        per = r["stage_s_per_image"]
        f = r.get("fscore_0.1")
        paper = r["paper_precision_recall"]
        by = ", ".join(f"{k} {100 * v:.0f}" for k, v in r["recall_by_class_0.1"].items() if v is not None)
        score = (f"{r['n_registered']}/{r['n_images']} registered, F {100 * f:.1f}% (P {100 * r['precision_0.1']:.1f}, "
                 f"R {100 * r['recall_0.1']:.1f}; recall {by}; {r['n_dense_references']} stereo references)" if f is not None else "no score (aerial triangulation failed)")
        out.append(("paper_real", f"zhlp {100 * r['gsd_m']:.1f} cm {r['overlap']} ({r['proxy']} proxy), P4RTK 4864 x 3648 "
                    f"through its lens, {r['surfaces']} surfaces, seed {r['scene_seed']} "
                    f"(paper: {r['paper_images']} images, " + (f"P {paper[0]}, R {paper[1]})" if paper else "AT failed)"),
                    "-", f"{score}; seconds a photograph: " + ", ".join(f"{k} {v:.1f}" for k, v in per.items()), "-"))
    return out


if __name__ == "__main__":
    main()
