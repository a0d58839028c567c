"""`sgpg run`: every stage from scene to score in one run folder, resumable (eval.pipeline.runner).

A stage whose config section, inputs and outputs are unchanged since it finished is skipped; the
others run in order. A failing stage leaves the earlier stages' outputs intact and writes its
reason into RUN/metrics.json (`status`: "failed at <stage>: <reason>").
"""

from __future__ import annotations

import logging
from pathlib import Path

from eval.config import RunConfig
from eval.pipeline.runner import Runner, get_stage, stage_names
from sgpg.contract.files import dumps
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import METRICS_FORMAT, read_json_file, write_text_atomic
from sgpg.contract.status import failed_at
from sgpg.errors import InputError

log = logging.getLogger(__name__)


SCORE_KEYS = ("precision", "recall", "fscore", "precision_90_m", "recall_90_m", "n_images", "n_registered")


def record_failure(paths: RunPaths, stage: str, exc: BaseException) -> None:
    """Write the failure into metrics.json, and take away what it can no longer vouch for: the scores move
    under `previous` (with the status they had) and the report and the recording go, so that nothing reads
    an earlier run's figures as this request's. Logged to sgpg.log only: the command says it in one line."""
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    try:
        doc = read_json_file(paths.metrics_json) if paths.metrics_json.is_file() else {}
    except Exception:            # a damaged metrics file is replaced by the failure record
        doc = {}
    doc = doc if isinstance(doc, dict) else {}
    previous = {k: doc.pop(k) for k in (*SCORE_KEYS, "status") if k in doc}
    if any(k in previous for k in SCORE_KEYS):
        doc["previous"] = previous
    doc["status"] = failed_at(stage, reason)
    doc.setdefault("format", METRICS_FORMAT)
    write_text_atomic(paths.metrics_json, dumps(doc))
    for stale in (paths.report_md, paths.report_png, paths.recording):
        stale.unlink(missing_ok=True)
    log.info("stage %s failed: %s", stage, reason)


def run_all(out: Path, cfg: RunConfig, until: str = "evaluate", force: bool = False, progress=None,
            only: list[str] | None = None, on_lock=None) -> Runner:
    """Run the stages up to `until` (or just `only`) in folder `out`, holding its lock while anything is
    written; returns the runner (timings, skipped)."""
    names = list(stage_names())
    todo = only or names[: names.index(until) + 1]
    with Runner(Path(out), cfg, progress, on_lock=on_lock) as runner:
        if not force and "scene" in todo:
            _keep_the_scene(runner)
        runner.run(todo, force, on_failure=lambda stage, exc: _failed(runner, stage.name, exc))
    return runner


def _keep_the_scene(runner: Runner) -> None:
    """Another scene (other settings or source) does not replace the one the plan, flight and scores were
    made on without --overwrite; the same scene damaged on disk is made again as it was (a repair)."""
    stage = get_stage("scene")
    later = [n for n in stage_names() if n != "scene" and n in runner.ledger.entries]
    exists = runner.paths.scene.exists() or runner.paths.scene.is_symlink()
    if not later or not exists or stage.in_place(runner.paths, runner.cfg) or runner.up_to_date(stage):
        return
    entry = runner.ledger.entries.get("scene") or {}
    if entry and (entry.get("config"), entry.get("inputs")) == runner.hashes(stage):
        return
    why = "; ".join(runner.why_stale(stage)[:3])
    raise InputError(f"this would replace {runner.paths.scene} ({why}) under the {', '.join(later)} results made on "
                     f"it; pass --overwrite to replace it, or give another --out")


def _failed(runner: Runner, stage: str, exc: BaseException) -> None:
    """A failure is written down only by the folder's writer: a refused second writer leaves it alone."""
    if runner.locked:
        record_failure(runner.paths, stage, exc)


def metrics(out: Path) -> dict:
    p = RunPaths(out).metrics_json
    return read_json_file(p) if p.is_file() else {}
