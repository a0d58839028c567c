"""Do plan-level scores predict the model? Rank correlation (Spearman) between plan-level scores and the end-to-end
F at 0.1 m over every finished run in the given folders (sweeps or single runs: any folder holding plan.json,
metrics.json and scene/), pooled, per scene and per world (the surfaces' realism profile and the lens, which no
plan-level score can see: the same plan over clean and hard surfaces scores differently).

    python -m bench.experiments.plan_predictor RUNS [RUNS ...] [--held-out RUNS ...] [--add]

Runs under --held-out were not looked at while the predictor's form was chosen: their correlation is the
independent judgement (the others informed the design, so theirs is not). Design and held-out are judged in
the world the predictor was designed in (clean surfaces, pinhole camera).

Scores, all from the plan and its proxy alone (sgpg.plan.predictor): the plan's reconstructable fraction as
plan.json holds it; the same recomputed here over the site's surface; the share of views in the largest piece
of the match graph; the predictor, the reconstructable fraction counting only those views; and of those, the
share its best pair triangulates within 0.1 m (accurate), and the same over the pairs dense stereo takes
(accurate_dense). Writes bench/results/plan_predictor.json with one row per run (so the correlations can be
recomputed as runs are added). Target (issue 29): pooled Spearman >= 0.8 in one world.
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


PLAIN = "clean surfaces, pinhole"     # the world of rows stored before it was recorded: their sweeps set neither


def world_of(run: Path, scene: dict) -> str:
    """What the plan cannot see: the surfaces' realism profile and the lens the photographs went through."""
    summary = run / "flight" / "summary.json"
    lens = (json.loads(summary.read_text()).get("lens") or {}).get("lens") if summary.is_file() else None
    profile = (scene.get("surfaces") or {}).get("profile", "clean")
    return f"{profile} surfaces, " + (f"lens {lens}" if lens else "pinhole")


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
    terms = predict(pts, nor, pos, yaw, pitch, cam, dmax, cfg.heuristic, site.raycaster, dense=True)
    row = {"run": run.name, "scene": scene.raw.get("name", rec.scene), "world": world_of(run, scene.raw),
           "planner": rec.planner,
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
    rho = float(spearmanr([r[score] for r in rs], [r["fscore_0.1"] for r in rs]).statistic)
    return None if np.isnan(rho) else rho            # undefined where the score or F does not vary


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
    worlds = sorted({r.get("world", PLAIN) for r in rows})
    plain = [r for r in rows if r.get("world", PLAIN) == PLAIN]
    return {"pooled": rho(rows), "by_scene": {s: rho([r for r in rows if r["scene"] == s]) for s in scenes},
            "by_world": {w: rho([r for r in rows if r.get("world", PLAIN) == w]) for w in worlds},
            "design": rho([r for r in plain if not r.get("held_out")]),
            "held_out": rho([r for r in plain if r.get("held_out")])}


def _terms(c: dict) -> str:
    def v(k):
        return "-" if c.get(k) is None else f"{c[k]:+.2f}"

    return (f"plan's reconstructable {v('plan_reconstructable')}, registrable share {v('registrable_share')}, "
            f"predicted {v('predicted')}, accurate {v('accurate')}"
            + (f", accurate_dense {c['accurate_dense']:+.2f} (its {c['n_accurate_dense']} runs)"
               if c.get("accurate_dense") is not None else ""))


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("plan_predictor")
    if not r:
        return []
    corr = r["correlations"]
    scenes = ", ".join(f"{k} {v['n']}" for k, v in corr["by_scene"].items())
    groups = [("pooled", f"every run, every world ({scenes})", corr["pooled"], False)]
    groups += [("world", f"the runs in {w}", c, w == PLAIN) for w, c in corr.get("by_world", {}).items()]
    groups += [(k, f"{what} ({PLAIN})", corr.get(k), False) for k, what in
               (("design", "the runs seen while designing it"), ("held_out", "the held-out runs"))]
    out = []
    for _, what, c, target in groups:
        if not c or c.get("accurate") is None:
            continue
        judged = ("predicted", "accurate") + (("accurate_dense",) if c.get("n_accurate_dense") == c["n"] else ())
        best = max(c[k] for k in judged)           # a score measured on a subset of the runs is not judged
        out.append(("plan_predictor", f"Spearman rho of plan-level scores against F at 0.1 m: {what}, {c['n']} runs",
                    f"a predictor >= {TARGET}" if target else "-", _terms(c), yes(best >= TARGET) if target else "-"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="*", help="sweep or run folders")
    ap.add_argument("--held-out", type=Path, nargs="*", default=[], help="folders of runs not seen while designing")
    ap.add_argument("--note", default="", help="what the runs are and which were seen while designing (kept by --add)")
    ap.add_argument("--add", action="store_true", help="keep the stored rows (their run folders may be gone) and add "
                    "these runs' rows, replacing stored rows of the same run and scene")
    args = ap.parse_args()
    rows = [scores_of(run) for run in run_folders(args.runs)]
    rows += [scores_of(run) | {"held_out": True} for run in run_folders(args.held_out)]
    note = args.note
    if args.add:
        new = {(r["run"], r["scene"]) for r in rows}
        stored = RESULTS / "plan_predictor.json"
        old = json.loads(stored.read_text()) if stored.is_file() else {}
        rows = [r for r in old.get("rows", []) if (r["run"], r["scene"]) not in new] + rows
        note = " ".join(x for x in (old.get("note", ""), note) if x)
    if not rows:
        raise SystemExit("no finished runs (plan.json, metrics.json and scene/) under " + " ".join(map(str, args.runs)))
    write("plan_predictor", {"target": TARGET, "predictor": "sgpg.plan.predictor (PredictorConfig defaults)",
                             "note": note, "rows": rows, "correlations": correlations(rows)})


if __name__ == "__main__":
    main()
