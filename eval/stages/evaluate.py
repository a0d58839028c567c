"""Evaluation stage: RUN/metrics.json, RUN/evaluation/ (distances for the pictures), RUN/report.md,
RUN/report.png (and RUN/run.rrd if asked)."""

from __future__ import annotations

from pathlib import Path

from eval.pipeline.stage import Stage
from sgpg.contract.paths import RunPaths


def outputs(cfg) -> tuple[str, ...]:
    return ("metrics_json", "evaluation", "report_md", "report_png") + (("recording",) if cfg.evaluate.recording else ())


def inputs(paths: RunPaths, cfg) -> list[Path]:
    return [paths.plan_json, paths.scene, paths.captures_json, paths.recon]


def run(src: RunPaths, out: RunPaths, cfg, progress) -> None:
    from eval.reporting.report import write_report
    from eval.scoring.evaluate import evaluate

    metrics, dist = evaluate(src, cfg.evaluate, progress)
    dist.save(out.distances)
    write_report(src, metrics, dist, out)
    if cfg.evaluate.recording:
        from eval.reporting.recording import write_recording

        if progress:
            progress(5, 5, "recording")
        write_recording(src, out.recording, metrics, dist)
    metrics.write(out.metrics_json)


STAGE = Stage("evaluate", "evaluate", outputs, inputs, run)
