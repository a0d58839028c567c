"""What the regression gate verifies before it judges a run: that the folder is what sgpg made of it.

- the ledger (RUN/stages.json) records every stage as finished, and each stage's recorded inputs and
  outputs still hash as they did (a file edited, replaced or removed behind the ledger's back shows);
- the scores agree with each other (F between precision and recall and their harmonic mean, registered
  no more than images) and with the files (the images counted against captures.json, the plan's figures
  against plan.json);
- the run's identity (scene, planner, proxy, camera, GSD), which every baseline records, for comparing like
  with like.
"""

from __future__ import annotations

from pathlib import Path

from eval.config import RunConfig
from eval.pipeline.ledger import Ledger, inputs_hash, path_hash
from eval.pipeline.runner import registry
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import PlanRecord, SceneRecord, read_captures
from sgpg.errors import InputError
from sgpg.options import set_path

IDENTITY = ("scene", "planner", "proxy", "camera", "gsd_m")


def _recorded_config(ledger: Ledger) -> RunConfig:
    """The config fields the stages' inputs depend on, as the ledger recorded them."""
    cfg = RunConfig()
    scene = (ledger.entries.get("scene") or {}).get("settings") or {}
    plan = (ledger.entries.get("plan") or {}).get("settings") or {}
    if scene.get("source"):
        cfg = set_path(cfg, "scene.source", scene["source"])
    if (plan.get("planner") or {}).get("proxy"):
        cfg = set_path(cfg, "plan.planner.proxy", plan["planner"]["proxy"])
    return cfg


def ledger_problems(folder: Path) -> list[str]:
    paths = RunPaths(folder)
    ledger = Ledger(paths.stages_json)
    if not ledger.entries:
        return [f"{folder} has no ledger ({paths.rel(paths.stages_json)}): not a run that sgpg made, or a broken one"]
    cfg, out = _recorded_config(ledger), []
    for stage in registry():
        e = ledger.entries.get(stage.name)
        if e is None:
            out.append(f"stage {stage.name} is not recorded as finished")
            continue
        changed = [name for name, h in (e.get("outputs") or {}).items()
                   if not hasattr(paths, name) or path_hash(getattr(paths, name)) != h]
        if changed:
            out.append(f"stage {stage.name}: {', '.join(changed)} changed since it finished")
        if inputs_hash(stage.inputs(paths, cfg)) != e.get("inputs"):
            out.append(f"stage {stage.name}: its inputs changed since it ran (it is stale)")
    return out


def score_problems(m: dict, folder: Path) -> list[str]:
    out = []
    for t, f in (m.get("fscore") or {}).items():
        p, r = (m.get("precision") or {}).get(t), (m.get("recall") or {}).get(t)
        if p is None or r is None:
            out.append(f"F at {t} m has no precision or recall beside it")
            continue
        mean = 2 * p * r / (p + r) if p + r > 0 else 0.0
        if not min(p, r) - 1e-6 <= f <= max(p, r) + 1e-6 or abs(f - mean) > 1e-4:
            out.append(f"F at {t} m is {f:.6g}, but precision {p:.6g} and recall {r:.6g} give {mean:.6g}")
    n_img, n_reg = m.get("n_images"), m.get("n_registered")
    if n_img is not None and n_reg is not None and n_reg > n_img:
        out.append(f"{n_reg} images registered of {n_img}")
    paths = RunPaths(folder)
    if paths.captures_json.is_file() and n_img is not None:
        caps = read_captures(paths.captures_json)
        missing = [c.image for c in caps if not c.path(paths.flight).is_file()]
        if len(caps) != n_img:
            out.append(f"metrics.json counts {n_img} images, captures.json lists {len(caps)}")
        if missing:
            out.append(f"{len(missing)} images listed in captures.json are missing (first {missing[0]})")
    if paths.plan_json.is_file() and isinstance(m.get("plan"), dict):
        plan = PlanRecord.from_json(paths.plan_json).metrics
        differ = [k for k, v in m["plan"].items() if k in plan and plan[k] != v]
        if differ:
            out.append(f"metrics.json's plan figures differ from plan.json's: {', '.join(differ)}")
    return out


def identity(folder: Path) -> dict:
    """What the run is of: scene (its scene.json name), planner, proxy, camera, GSD, from the run's own files."""
    paths = RunPaths(folder)
    if not paths.plan_json.is_file():
        raise InputError(f"{folder} has no plan.json: its scene, planner and camera are unknown")
    plan = PlanRecord.from_json(paths.plan_json)
    scene = SceneRecord.from_folder(paths.scene).name if paths.scene_json.is_file() else None
    return {"scene": scene, "planner": plan.planner, "proxy": plan.proxy, "camera": plan.camera.get("name"),
            "gsd_m": plan.gsd_m}


def identity_problems(baseline: dict, run: dict, where: str) -> None:
    """Refuse (one line) a baseline of another scene, planner, proxy, camera or GSD than the run."""
    recorded = baseline.get("run")
    if not isinstance(recorded, dict):
        raise InputError(f"{where} records no run identity ({', '.join(IDENTITY)}): make it again with --update")
    differ = [f"{k} {recorded.get(k)!r} (the run's: {run.get(k)!r})" for k in IDENTITY if recorded.get(k) != run.get(k)]
    if differ:
        raise InputError(f"{where} is a baseline of another run: {'; '.join(differ)}")
