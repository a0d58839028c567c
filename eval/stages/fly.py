"""Flight stage: RUN/flight/ (images, captures.json, telemetry.csv, summary.json)."""

from __future__ import annotations

from pathlib import Path

from eval.pipeline.stage import Stage, StageFailed
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import PlanRecord
from sgpg.contract.status import Outcome


def inputs(paths: RunPaths, cfg) -> list[Path]:
    return [paths.plan_json, paths.scene]


def run(src: RunPaths, out: RunPaths, cfg, progress) -> None:
    from sim.flight import fly

    plan = PlanRecord.from_json(src.plan_json)
    s = fly(plan, src.scene, out.flight, cfg.flight, progress)
    if s.outcome is not Outcome.OK:
        raise StageFailed(f"flight {s.status} at {s.crash_location} after {s.captures} of {s.planned} captures "
                          f"(kept in flight/)")


STAGE = Stage("fly", "flight", lambda cfg: ("flight",), inputs, run)
