"""`sgpg run`: every stage from scene to score in one run folder, resumable (eval.pipeline.runner).

A stage whose config section, inputs and outputs are unchanged since it finished is skipped; the
others run in order. A failing stage leaves the earlier stages' outputs intact and writes its
reason into RUN/metrics.json (`status`: "failed at <stage>: <reason>").
"""

from __future__ import annotations

import logging
from pathlib import Path

from eval.config import RunConfig
from eval.pipeline.runner import Runner, stage_names
from sgpg.contract.files import dumps
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import METRICS_FORMAT, read_json_file, write_text_atomic
from sgpg.contract.status import failed_at

log = logging.getLogger(__name__)


def record_failure(paths: RunPaths, stage: str, exc: BaseException) -> None:
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    try:
        doc = read_json_file(paths.metrics_json) if paths.metrics_json.is_file() else {}
    except Exception:            # a damaged metrics file is replaced by the failure record
        doc = {}
    doc = doc if isinstance(doc, dict) else {}
    doc["status"] = failed_at(stage, reason)
    doc.setdefault("format", METRICS_FORMAT)
    write_text_atomic(paths.metrics_json, dumps(doc))
    log.error("stage %s failed: %s", stage, reason)


def run_all(out: Path, cfg: RunConfig, until: str = "evaluate", force: bool = False, progress=None,
            only: list[str] | None = None) -> Runner:
    """Run the stages up to `until` (or just `only`) in folder `out`; returns the runner (timings, skipped)."""
    names = list(stage_names())
    todo = only or names[: names.index(until) + 1]
    runner = Runner(Path(out), cfg, progress)
    runner.run(todo, force, on_failure=lambda stage, exc: record_failure(runner.paths, stage.name, exc))
    return runner


def metrics(out: Path) -> dict:
    p = RunPaths(out).metrics_json
    return read_json_file(p) if p.is_file() else {}
