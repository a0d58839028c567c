"""Progress a person can read: one bar per stage, labelled with the stage and the sub-step running,
integer counts. Library code reports `(done, total, label)`; this turns it into a tqdm bar on stderr, or,
when stderr is not a terminal (a log file, CI), into plain lines: one when the sub-step changes and one per
tenth of the work, never a line of carriage returns."""

from __future__ import annotations

import logging
import sys
import time


def _terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class PlainProgress:
    """Progress as whole lines for a stream that is not a terminal."""

    def __init__(self, stage: str):
        self.stage, self.label, self.tenth, self.t0 = stage, None, -1, time.monotonic()

    def __call__(self, done, total, label: str = "") -> None:
        total, done = max(int(total), 1), int(done)
        tenth = min(10, 10 * done // total)
        if label == self.label and tenth == self.tenth:
            return
        self.label, self.tenth = label, tenth
        name = f"{self.stage}: {label}" if label else self.stage
        print(f"sgpg: {name} {min(done, total)}/{total} [{time.monotonic() - self.t0:.0f} s]", file=sys.stderr,
              flush=True)

    def close(self) -> None:
        pass


class StageBar:
    def __init__(self, stage: str, enabled: bool = True):
        self.stage, self.enabled, self.bar, self.label = stage, enabled, None, ""
        self.plain = PlainProgress(stage) if enabled and not _terminal() else None

    def __call__(self, done, total, label: str = "") -> None:
        if not self.enabled:
            return
        if self.plain is not None:
            self.plain(done, total, label)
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

    def __call__(self, stage: str):
        return StageBar(stage, self.enabled)


class TqdmHandler(logging.StreamHandler):
    """Log lines printed above the progress bars instead of through them."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:         # logging must never raise
            self.handleError(record)
