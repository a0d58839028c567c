"""Plan stage: RUN/plan.json, RUN/mission/, RUN/plan.png, RUN/planning/ (and RUN/plan.rrd if asked)."""

from __future__ import annotations

from pathlib import Path

from eval.pipeline.stage import Stage
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import SceneRecord
from sgpg.errors import InputError


def outputs(cfg) -> tuple[str, ...]:
    return ("plan_json", "mission", "plan_png", "planning") + (("plan_rrd",) if cfg.plan.recording else ())


def inputs(paths: RunPaths, cfg) -> list[Path]:
    try:
        scene = SceneRecord.from_folder(paths.scene)
    except InputError:              # no scene yet: the plan cannot be up to date
        return [paths.scene_json]
    return [paths.scene_json, scene.proxy_path(paths.scene, cfg.plan.planner.proxy)]


def run(src: RunPaths, out: RunPaths, cfg, progress) -> None:
    from sgpg.plan.output import write_plan
    from sgpg.plan.planner import plan

    scene = SceneRecord.from_folder(src.scene)
    if scene.origin is not None:              # refuse a height reference that cannot be had before planning
        from sgpg.mission import check_mission_request

        check_mission_request(cfg.plan.mission, scene)
    result = plan(src.scene, cfg.plan.planner, progress)
    write_plan(result, scene, out, out.plan_rrd if cfg.plan.recording else None, cfg.plan.mission)


STAGE = Stage("plan", "plan", outputs, inputs, run)
