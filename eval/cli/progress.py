"""Progress a person can read: one bar per stage, labelled with the stage and the sub-step running,
integer counts. Library code reports `(done, total, label)`; this turns it into a tqdm bar on stderr."""

from __future__ import annotations

import logging
import sys


class StageBar:
    def __init__(self, stage: str, enabled: bool = True):
        self.stage, self.enabled, self.bar, self.label = stage, enabled, None, ""

    def __call__(self, done, total, label: str = "") -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        total, done = max(int(total), 1), int(done)
        if self.bar is None:
            self.bar = tqdm(total=total, desc=self.stage, unit="", leave=False, file=sys.stderr, dynamic_ncols=True,
                            bar_format="{desc} {n}/{total} {bar} [{elapsed}]")
        elif self.bar.total != total:
            self.bar.reset(total=total)
        if label != self.label:
            self.label = label
            self.bar.set_description_str(f"{self.stage}: {label}" if label else self.stage, refresh=False)
        self.bar.n = min(done, total)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class Bars:
    """stage name -> StageBar (what eval.pipeline.runner.Runner takes as `progress`)."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled

    def __call__(self, stage: str) -> StageBar:
        return StageBar(stage, self.enabled)


class TqdmHandler(logging.StreamHandler):
    """Log lines printed above the progress bars instead of through them."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:         # logging must never raise
            self.handleError(record)
