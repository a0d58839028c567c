"""The paper's overlap study at the real camera, flown (issue 30, items 3 and 4): zhlp runs of sgpg-v1 with
the real Phantom 4 RTK (4864 x 3648) through its published lens (p4rtk_2018), self-calibrated by SfM (OPENCV), on
a surface profile; what each stage costs per photograph, and the score beside the paper's Table 2 row.

    sgpg run --out RUNS/real_45-45 --scene zhlp --planner sgpg-v1 --gsd 0.02 --overlap 45-45 --camera p4rtk \\
        --lens p4rtk_2018 --sfm-camera OPENCV --surfaces default
    python -m bench.experiments.paper_real RUNS/real_45-45 [RUNS/real_66-66 ...] [--keep]

Reads the run folders (stages.json, flight/summary.json, recon/summary.json, metrics.json); measures nothing
itself. Writes bench/results/paper_real.json: a row per run (its cost per photograph and stage, its score), and
per geometry and surface profile (proxy, GSD, surfaces) the calibration check of item 3 over the seeds given:
per overlap the seeds' F and whether each fails as the paper's did (aerial triangulation failed, or F at least
10 points below 53-53's of the same seed), and, once all seven overlaps have a run, the rank correlation of the
mean F with the paper's (its failed runs ranked lowest, as F 0). `--keep` keeps the stored rows of runs not given
again (each with the note it was measured under): a study can grow run by run when earlier run folders are gone.
A run folder that holds only a plan (`sgpg plan`) whose flight would be another given run's (the same scene and
the same plan but for the overlap asked: on zhlp's box proxy at the real P4RTK, 66-33 and 66-8 give the same 88
views) takes that run's measurements, marked `flown_as`, instead of being flown again.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

from bench.common import RESULTS, write, yes
from bench.experiments.table2 import OVERLAPS, TABLE2
from eval.reconstruction.calibration import calibration_error, camera_label

PAPER = {ov: (images, pr) for ov, (images, _, pr) in TABLE2.items()}   # images, (precision, recall) or None
FAILS = tuple(ov for ov, (_, _, pr) in TABLE2.items() if pr is None)   # AT failed in the paper: 45-45, 66-8
RHO_TARGET = 0.7                        # issue 30: rank correlation of F with the paper's
DROP = 0.10                             # or whose F falls this far below 53-53's: the paper's criterion


def paper_f(overlap: str) -> float:
    """The paper's F at 0.1 m (fraction) from its precision and recall; 0 where its AT failed."""
    pr = PAPER[overlap][1]
    return 0.0 if pr is None else 2 * pr[0] * pr[1] / (pr[0] + pr[1]) / 100


def _json(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def _overlap(plan: dict) -> str:
    f, s = (round(100 * v) for v in plan["overlap"]) if isinstance(plan["overlap"], list) else \
        (round(100 * plan["overlap"]["forward"]), round(100 * plan["overlap"]["side"]))
    return f"{f}-{s}"


def _flight_inputs(run: Path) -> tuple | None:
    """What a run's flight depends on: its scene's outputs and its plan without the overlap asked (the views,
    route, legs and sorties the overlap gave); None without a plan."""
    plan = _json(run / "plan.json")
    if not plan:
        return None
    plan.pop("overlap", None)
    scene = _json(run / "stages.json").get("stages", {}).get("scene", {}).get("outputs")
    return scene, json.dumps(plan, sort_keys=True)


def flown_as(run: Path, flown: list[Path]) -> Path | None:
    """The flown run among `flown` whose flight this plan-only run would repeat, or None."""
    if (run / "metrics.json").is_file():
        return None
    key = _flight_inputs(run)
    return next((f for f in flown if f != run and key is not None and (f / "metrics.json").is_file()
                 and _flight_inputs(f) == key), None)


def _span(stages: dict) -> dict:
    """When the run began (its first stage's end less its seconds) and ended (its last stage's end), ISO times."""
    from datetime import datetime, timedelta

    done = [(datetime.fromisoformat(e["finished"]), e.get("seconds") or 0.0) for e in stages.values() if e.get("finished")]
    if not done:
        return {"started": None, "ended": None}
    first = min(done)
    return {"started": (first[0] - timedelta(seconds=first[1])).isoformat(timespec="seconds"),
            "ended": max(done)[0].isoformat(timespec="seconds")}


def study_wall_s(rows: list[dict]) -> float | None:
    """Wall-clock seconds from the first run's start to the last one's end, None without times."""
    from datetime import datetime

    if not rows or any(r.get("started") is None or r.get("ended") is None for r in rows):
        return None
    return (max(datetime.fromisoformat(r["ended"]) for r in rows)
            - min(datetime.fromisoformat(r["started"]) for r in rows)).total_seconds()


def row(run: Path, flown: list[Path] = ()) -> dict:
    same = flown_as(run, list(flown))
    if same is not None:
        ov = _overlap(_json(run / "plan.json"))
        return {**row(same), "run": run.name, "overlap": ov, "flown_as": same.name,
                "paper_images": PAPER.get(ov, (None, None))[0], "paper_precision_recall": PAPER.get(ov, (None, None))[1]}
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
    if "unrotated_rms_px" not in cal and sfm.get("camera") and flight.get("lens"):   # a run from before that figure
        cal = calibration_error(sfm["camera"], flight["lens"])
    return {"run": run.name, "status": m.get("status"), "alignment_error_m": m.get("alignment_error_m"),
            "reconstructed": stages.get("reconstruct", {}).get("finished"), **_span(stages),
            "code": stages.get("reconstruct", {}).get("code"), "scene_seed": (stages.get("scene", {}).get("settings") or {}).get("seed"), "overlap": ov, "camera": plan.get("camera", {}).get("name"), "gsd_m": plan.get("gsd_m"),
            "proxy": plan.get("proxy"),
            "surfaces": (stages.get("scene", {}).get("settings") or {}).get("surfaces"),
            "paint_contrast": (stages.get("scene", {}).get("settings") or {}).get("paint_contrast"),
            "lens": (stages.get("fly", {}).get("settings") or {}).get("lens"),
            "sfm_camera": camera_label((stages.get("reconstruct", {}).get("settings") or {}).get("sfm") or {}),
            "n_images": m.get("n_images", n), "n_registered": m.get("n_registered"),
            **{f"{k}_0.1": (m.get(k) or {}).get("0.1") for k in ("precision", "recall", "fscore")},
            "fscore_buildings_0.1": ((m.get("without_ground") or {}).get("fscore") or {}).get("0.1"),
            "recall_by_class_0.1": {k: (v.get("recall") or {}).get("0.1") for k, v in (m.get("by_class") or {}).items()},
            "calibration_rms_px": cal.get("reprojection_rms_px"), "calibration_unrotated_rms_px": cal.get("unrotated_rms_px"),
            "n_dense_references": (recon.get("dense") or {}).get("n_references"), "stage_s": seconds,
            "stage_s_per_image": {k: v / n for k, v in seconds.items() if v is not None},
            "reconstruct_steps_s": steps, "paper_images": PAPER.get(ov, (None, None))[0],
            "paper_precision_recall": PAPER.get(ov, (None, None))[1]}


def _score(r: dict) -> float:
    """F at 0.1 m, 0 when the run failed (a failed aerial triangulation scores nothing)."""
    return (r.get("fscore_0.1") or 0.0) if r.get("status") == "ok" else 0.0


def group_key(r: dict) -> tuple:
    """What a calibration group shares: proxy, GSD, surface profile and its paint contrast (None: the profile's
    own), lens and SfM camera."""
    return (r["proxy"], r["gsd_m"], r["surfaces"], r.get("paint_contrast"), r.get("lens"), r.get("sfm_camera"))


def calibration(rows: list[dict]) -> list[dict]:
    """Item 3's check per group (group_key): per overlap the seeds' F and failures, and the rank correlation
    of the mean F with the paper's when every overlap has a run."""
    from scipy.stats import spearmanr

    groups = defaultdict(list)
    for r in rows:
        groups[group_key(r)].append(r)
    out = []
    for (proxy, gsd, surfaces, paint, lens, sfm_camera), rs in sorted(groups.items(), key=lambda kv: str(kv[0])):
        ref = {r["scene_seed"]: _score(r) for r in rs if r["overlap"] == "53-53"}
        per = {}
        for ov in OVERLAPS:
            runs = sorted((r for r in rs if r["overlap"] == ov), key=lambda r: r["scene_seed"])
            if runs:
                per[ov] = {"seeds": [r["scene_seed"] for r in runs], "fscore": [_score(r) for r in runs],
                           "failed": [r["status"] != "ok" or (r["scene_seed"] in ref and ov != "53-53"
                                                              and _score(r) <= ref[r["scene_seed"]] - DROP)
                                      for r in runs]}
                per[ov]["mean_fscore"] = sum(per[ov]["fscore"]) / len(runs)
        full = len(per) == len(OVERLAPS)
        rho = float(spearmanr([per[o]["mean_fscore"] for o in OVERLAPS], [paper_f(o) for o in OVERLAPS]).statistic) \
            if full else None
        out.append({"proxy": proxy, "gsd_m": gsd, "surfaces": surfaces, "paint_contrast": paint, "lens": lens,
                    "sfm_camera": sfm_camera,
                    "overlaps": per, "spearman_with_paper": rho,
                    "paper_failures_reproduced": {o: per[o]["failed"] for o in FAILS if o in per}})
    return out


def merged(stored: dict, rows: list[dict], note: str) -> list[dict]:
    """The new rows (each with `note`) after the stored ones of runs not among them (each keeping the note of
    the file it was stored in, when it had none of its own)."""
    new = {r["run"] for r in rows}
    kept = [{**r, "note": r.get("note") or stored.get("note", "")} for r in stored.get("rows", [])
            if r["run"] not in new]
    return kept + [{**r, "note": note} for r in rows]


def reread(stored: dict) -> dict:
    """`stored` with each row whose run folder (in stored["runs"]) still exists read again from it, its note kept."""
    folders = [Path(r) for r in stored.get("runs", [])]
    by_name = {f.name: f for f in folders if (f / "stages.json").is_file()}
    rows = [{**row(by_name[r["run"]], folders), "note": r.get("note") or stored.get("note", "")}
            if r["run"] in by_name else r for r in stored.get("rows", [])]
    return {**stored, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--note", default="", help="how the runs were made (the code they were reconstructed with)")
    ap.add_argument("--keep", action="store_true", help="keep the stored rows of runs not given again")
    ap.add_argument("--reread", action="store_true", help="with --keep: read the kept rows again from their run "
                    "folders where these still exist (each keeping its note), for figures added since")
    a = ap.parse_args()
    rows = [row(r, a.runs) for r in a.runs]
    runs = [str(r) for r in a.runs]
    if a.keep:
        stored = _json(RESULTS / "paper_real.json")
        if a.reread:
            stored = reread(stored)
        rows = merged(stored, rows, a.note)
        runs = [r for r in stored.get("runs", []) if Path(r).name not in {x.name for x in a.runs}] + runs
    write("paper_real", {"runs": runs, "note": a.note, "rows": rows, "calibration": calibration(rows)})


def _calibration_row(c: dict) -> tuple[str, str, str, str, str]:
    per = c["overlaps"]
    cells = "; ".join(f"{o} " + "/".join(f"{100 * f:.1f}{'*' if x else ''}" for f, x in zip(v["fscore"], v["failed"]))
                      for o, v in per.items())
    rho = c["spearman_with_paper"]
    fails = all(all(v) for v in c["paper_failures_reproduced"].values()) and \
        len(c["paper_failures_reproduced"]) == len(FAILS)
    return ("paper_real", f"calibration: {_group(c)}: F % per overlap and seed (* fails as the paper's: AT failed "
            "or 10 points below 53-53)",
            f"{' and '.join(FAILS)} fail, rank correlation >= {RHO_TARGET}",
            cells + (f"; rank correlation {rho:+.2f}" if rho is not None else f"; {len(per)} of {len(OVERLAPS)} "
                     "overlaps run"),
            yes(None if rho is None else fails and rho >= RHO_TARGET))


def _speed_rows(c: dict, rows: list[dict]) -> list[tuple[str, str, str, str, str]]:
    """The seven-run study's wall clock (issue 30 item 4) for each seed of the group that has every overlap, each
    run once."""
    by_seed = defaultdict(list)
    for r in rows:
        if group_key(r) == group_key(c) and not r.get("flown_as"):
            by_seed[r["scene_seed"]].append(r)
    out = []
    for seed, mine in sorted(by_seed.items(), key=lambda kv: str(kv[0])):
        wall = study_wall_s(mine)
        if len(mine) != len(OVERLAPS) or {r["overlap"] for r in mine} != set(OVERLAPS) or wall is None:
            continue
        n = sum(r["n_images"] for r in mine)
        stage = {k: sum(r["stage_s"].get(k) or 0.0 for r in mine) / n for k in ("fly", "reconstruct", "evaluate")}
        out.append(("paper_real", f"the seven-run study end to end, {_group(c)}, seed {seed}: wall clock, 2 workers",
                    "<= 2 h", f"{wall / 3600:.2f} h for {n} photographs ({wall / n:.1f} s a photograph; a worker's "
                    "seconds a photograph: " + ", ".join(f"{k} {v:.1f}" for k, v in stage.items()) + ")",
                    yes(wall <= 7200)))
    return out


def _group(c: dict) -> str:
    paint = "" if c.get("paint_contrast") is None else f" (paint contrast {c['paint_contrast']:g})"
    return (f"zhlp {100 * c['gsd_m']:.1f} cm, {c['proxy']} proxy, {c['surfaces']} surfaces{paint}, lens {c.get('lens')}, "
            f"SfM camera {c.get('sfm_camera')}")


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """The calibration check and the study's wall clock per group; the runs themselves are on the results page."""
    d = load("paper_real")
    if not d:
        return []
    out = []
    for c in d.get("calibration", []):
        out.append(_calibration_row(c))
        out.extend(_speed_rows(c, d["rows"]))
    return out


if __name__ == "__main__":
    main()
