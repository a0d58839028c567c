"""Where a command's log goes: the console (warnings and up, above the progress bars) and RUN/sgpg.log,
opened only once the command holds the run folder's lock, so that a command that writes nothing there
(regress, check, an up-to-date stage) leaves the folder as it was, read-only folders included. Records
logged before that are kept and written first."""

from __future__ import annotations

import logging
from pathlib import Path

from sgpg.contract.paths import RunPaths

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
MAX_BUFFERED = 10_000


class RunLogHandler(logging.Handler):
    def __init__(self):
        super().__init__(logging.INFO)
        self.setFormatter(logging.Formatter(FORMAT))
        self.buffer: list[logging.LogRecord] = []
        self.file: logging.FileHandler | None = None

    def attach(self, paths: RunPaths) -> None:
        """Write into paths.log_file from now on (the records so far first)."""
        if self.file is not None and Path(self.file.baseFilename) == paths.log_file.resolve():
            return
        if self.file is not None:
            self.file.close()
        self.file = logging.FileHandler(paths.log_file)
        self.file.setFormatter(self.formatter)
        for record in self.buffer:
            self.file.emit(record)
        self.buffer.clear()

    def emit(self, record: logging.LogRecord) -> None:
        if self.file is not None:
            self.file.emit(record)
        elif len(self.buffer) < MAX_BUFFERED:
            self.buffer.append(record)

    def close(self) -> None:
        if self.file is not None:
            self.file.close()
            self.file = None
        super().close()


RUN_LOG = RunLogHandler()


def setup_logging(verbosity: int) -> None:
    from eval.cli.progress import TqdmHandler

    root = logging.getLogger()
    for h in list(root.handlers):
        root.removeHandler(h)
        if h is RUN_LOG:
            h.close()
    RUN_LOG.buffer.clear()
    console = TqdmHandler()
    console.setLevel(logging.WARNING - 10 * min(verbosity, 2))
    console.setFormatter(logging.Formatter("sgpg: %(levelname)s: %(message)s"))
    root.addHandler(console)
    root.addHandler(RUN_LOG)
    root.setLevel(logging.DEBUG if verbosity >= 2 else logging.INFO)
    for noisy in ("matplotlib", "PIL", "trimesh", "numba"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
