"""The plan stage's files: plan.json (written last), mission/ (every client's format), plan.png, and
planning/ (the geometry picture and the flight polyline that the report and the recording read, and the
planner's wall-clock times).

`write_plan` writes into any folder laid out as a run (the pipeline gives it a staging folder and
moves the outputs into place once everything is written)."""

from __future__ import annotations

import logging
from pathlib import Path

from sgpg.contract.files import dumps
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import SceneRecord, write_text_atomic
from sgpg.mission.config import MissionConfig
from sgpg.plan.planner import PlanResult

log = logging.getLogger(__name__)

PLAN_OUTPUTS = ("plan_json", "mission", "plan_png", "planning")


def plan_views(result: PlanResult):
    vp = result.viewpoints
    return vp.position, vp.directions, vp.kind


def write_plan(result: PlanResult, scene: SceneRecord, out: RunPaths, rerun_file: Path | None = None,
               mission: MissionConfig = MissionConfig()) -> list[Path]:
    """Write the plan's files under `out`; returns the paths written (plan.json last)."""
    from sgpg.plan.viz import overview_png, save_plan_recording

    out.root.mkdir(parents=True, exist_ok=True)
    out.planning.mkdir(exist_ok=True)
    result.picture.save(out.plan_geometry)
    result.flight.save(out.flight_polyline)
    write_text_atomic(out.plan_timings, dumps(result.timings, ndigits=3))
    written = [out.planning]
    out.mission.mkdir(exist_ok=True)
    if scene.origin is None:
        log.warning("no mission files: the scene has no geodetic origin (give one with `sgpg scene --origin "
                    "LAT,LON,H` or a georeferenced input); plan.json and the simulation do not need it")
    else:
        from sgpg.mission import export_plan

        export_plan(result.record, scene, result.site, result.config, mission, out.mission)
    written.append(out.mission)
    cfg = result.record
    overview_png(out.plan_png, result.picture, plan_views(result), result.flight.points,
                 title=f"{cfg.planner} plan on {cfg.proxy}: {len(result.viewpoints)} viewpoints")
    written.append(out.plan_png)
    if rerun_file is not None:
        save_plan_recording(Path(rerun_file), result.picture, result.flight.points, plan_views(result))
    result.record.write(out.plan_json)
    written.append(out.plan_json)
    return written
