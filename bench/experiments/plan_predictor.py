"""Do plan-level scores predict the model? Rank correlation (Spearman) between plan-level scores and the end-to-end
F at 0.1 m over every finished run in the given folders (sweeps or single runs: any folder holding plan.json,
metrics.json and scene/), pooled and per scene.

    python -m bench.experiments.plan_predictor RUNS [RUNS ...] [--held-out RUNS ...] [--add]

Runs under --held-out were not looked at while the predictor's form was chosen: their correlation is the
independent judgement (the others informed the design, so theirs is not).

Scores, all from the plan and its proxy alone (sgpg.plan.predictor): the plan's reconstructable fraction as
plan.json holds it; the same recomputed here over the site's surface; the share of views in the largest piece
of the match graph; the predictor, the reconstructable fraction counting only those views; and of those, the
share its best pair triangulates within 0.1 m (accurate). Writes
bench/results/plan_predictor.json with one row per run (so the correlations can be recomputed as runs are added).
Target (issue 29): pooled Spearman >= 0.8.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench.common import RESULTS, write, yes

TARGET = 0.8
SCORES = ("plan_reconstructable", "reconstructable", "registrable_share", "predicted", "accurate", "accurate_dense")


def run_folders(roots: list[Path]) -> list[Path]:
    """Every folder under roots (roots included) with a plan, a score and its scene, sorted."""
    found = set()
    for root in roots:
        for plan in [root / "plan.json", *root.rglob("plan.json")]:
            run = plan.parent
            if plan.is_file() and (run / "metrics.json").is_file() and (run / "scene" / "scene.json").is_file():
                found.add(run)
    return sorted(found)


def scores_of(run: Path) -> dict:
    """The row of one run: what it was, its F at 0.1 m and the plan-level scores."""
    from sgpg.contract.records import PlanRecord, SceneRecord
    from sgpg.geometry.camera import Camera
    from sgpg.plan.planner import PlanConfig, judged_distance, scored_samples
    from sgpg.plan.predictor import predict
    from sgpg.primitives.candidates import GeometryConfig
    from sgpg.site.build import build_site
    from sgpg.site.proxy import load_proxy

    rec = PlanRecord.from_dict(json.loads((run / "plan.json").read_text()))
    m = json.loads((run / "metrics.json").read_text())
    scene = SceneRecord.from_folder(run / "scene")
    cfg = PlanConfig(GeometryConfig(rec.gsd_m), planner=rec.planner, proxy=rec.proxy, seed=rec.seed)
    site = build_site(load_proxy(scene.proxy_path(run / "scene", rec.proxy)), cfg.geometry.sdsm, scene.ground_z,
                      scene.area)
    cam = Camera.from_dict(rec.camera)
    vps = rec.viewpoints
    pos = np.array([v.position for v in vps], float)
    target = np.array([v.target for v in vps], float)
    yaw, pitch = np.radians([v.yaw_deg for v in vps]), np.radians([v.pitch_deg for v in vps])
    pts, nor = scored_samples(site, cfg)
    dmax = cfg.heuristic.dmax_factor * judged_distance(cfg, cam, pos, target)
    terms = predict(pts, nor, pos, yaw, pitch, cam, dmax, cfg.heuristic, site.raycaster)
    row = {"run": run.name, "scene": scene.raw.get("name", rec.scene), "planner": rec.planner,
           "overlap": list(rec.overlap), "n_images": m.get("n_images"), "n_registered": m.get("n_registered"),
           "fscore_0.1": (m.get("fscore") or {}).get("0.1"),
           "plan_reconstructable": rec.metrics.get("reconstructable_fraction"), **terms}
    print(json.dumps(row), flush=True)
    return row


def _rho(spearmanr, rows: list[dict], score: str) -> float | None:
    """Spearman rho of `score` against F over the rows that have it (rows stored before a score was added lack
    it), None when all of them lack it."""
    rs = [r for r in rows if r.get(score) is not None]
    if len(rs) < 3:
        return None
    return float(spearmanr([r[score] for r in rs], [r["fscore_0.1"] for r in rs]).statistic)


def correlations(rows: list[dict]) -> dict:
    """Spearman rho of every score against F, pooled and per scene (None with fewer than 3 runs)."""
    from scipy.stats import spearmanr

    def rho(rs):
        rs = [r for r in rs if r.get("fscore_0.1") is not None]
        if len(rs) < 3:
            return {"n": len(rs)} | {s: None for s in SCORES}
        return {"n": len(rs), "n_accurate_dense": sum(r.get("accurate_dense") is not None for r in rs)} | \
            {s: _rho(spearmanr, rs, s) for s in SCORES}

    scenes = sorted({r["scene"] for r in rows})
    return {"pooled": rho(rows), "by_scene": {s: rho([r for r in rows if r["scene"] == s]) for s in scenes},
            "design": rho([r for r in rows if not r.get("held_out")]),
            "held_out": rho([r for r in rows if r.get("held_out")])}


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("plan_predictor")
    if not r:
        return []
    out = []
    scenes = ", ".join(f"{k} {v['n']}" for k, v in r["correlations"]["by_scene"].items())
    for key, what in (("pooled", f"every run ({scenes})"), ("design", "the runs seen while designing it"),
                      ("held_out", "the held-out runs")):
        c = r["correlations"].get(key)
        if not c or c.get("accurate") is None:
            continue
        out.append(("plan_predictor", f"Spearman rho of plan-level scores against F at 0.1 m: {what}, {c['n']} runs",
                    f"a predictor >= {TARGET}",
                    f"plan's reconstructable {c['plan_reconstructable']:+.2f}, registrable share "
                    f"{c['registrable_share']:+.2f}, predicted {c['predicted']:+.2f}, accurate {c['accurate']:+.2f}"
                    + (f", accurate_dense {c['accurate_dense']:+.2f} (its {c['n_accurate_dense']} runs)"
                       if c.get("accurate_dense") is not None else ""),
                    yes(max(c["predicted"], c["accurate"]) >= TARGET)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="*", help="sweep or run folders")
    ap.add_argument("--held-out", type=Path, nargs="*", default=[], help="folders of runs not seen while designing")
    ap.add_argument("--add", action="store_true", help="keep the stored rows (their run folders may be gone) and add "
                    "these runs' rows, replacing stored rows of the same run and scene")
    args = ap.parse_args()
    rows = [scores_of(run) for run in run_folders(args.runs)]
    rows += [scores_of(run) | {"held_out": True} for run in run_folders(args.held_out)]
    if args.add:
        new = {(r["run"], r["scene"]) for r in rows}
        stored = RESULTS / "plan_predictor.json"
        old = json.loads(stored.read_text())["rows"] if stored.is_file() else []
        rows = [r for r in old if (r["run"], r["scene"]) not in new] + rows
    if not rows:
        raise SystemExit("no finished runs (plan.json, metrics.json and scene/) under " + " ".join(map(str, args.runs)))
    write("plan_predictor", {"target": TARGET, "predictor": "sgpg.plan.predictor (PredictorConfig defaults)",
                             "rows": rows, "correlations": correlations(rows)})


if __name__ == "__main__":
    main()
