"""The stage registry and the one runner that `sgpg run`, the single-stage commands and sweeps share.

Each stage declares its config section, its inputs and outputs (names of `RunPaths` entries) and a
`run(src, out, cfg, progress)` that reads from the run folder `src` and writes into `out`, a
staging folder laid out like a run. The runner skips a stage whose ledger entry still matches
(eval.pipeline.ledger), otherwise runs it into RUN/.staging-<stage>/, moves the outputs into place and
records completion last. A failure leaves the earlier outputs (and the stage's previous outputs)
as they were and writes the reason into RUN/metrics.json.
"""

from __future__ import annotations

import logging
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from eval.config import RunConfig
from eval.pipeline import lock
from eval.pipeline.ledger import Ledger, config_hash, inputs_hash, settings
from eval.pipeline.provenance import code_version
from eval.pipeline.stage import Stage, StageFailed
from eval.stages import STAGES
from sgpg.contract.paths import RunPaths
from sgpg.errors import InputError

log = logging.getLogger(__name__)


def registry() -> tuple[Stage, ...]:
    return STAGES


def stage_names() -> tuple[str, ...]:
    return tuple(s.name for s in registry())


def get_stage(name: str) -> Stage:
    for s in registry():
        if s.name == name:
            return s
    raise InputError(f"unknown stage {name!r}; stages: {', '.join(stage_names())}")


def _remove(p: Path) -> None:
    if p.is_symlink() or p.is_file():
        p.unlink()
    elif p.is_dir():
        shutil.rmtree(p)


@dataclass
class Runner:
    root: Path
    cfg: RunConfig
    progress: Callable[[str], Callable] | None = None     # stage name -> (done, total, label) callback
    timings: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)
    on_lock: Callable[[RunPaths], None] | None = None      # called once the folder is this process's to write

    def __post_init__(self):
        self.paths = RunPaths(self.root)
        self.ledger = Ledger(self.paths.stages_json)
        self.locked = False

    def lock(self) -> None:
        """Make the folder this process's to write (eval.pipeline.lock): before any stage runs, never for
        a stage that is up to date, so that a command with nothing to do writes nothing."""
        if self.locked:
            return
        if self.paths.root.exists() and not self.paths.root.is_dir():
            raise InputError(f"{self.paths.root} is a file, not a run folder")
        self.paths.root.mkdir(parents=True, exist_ok=True)
        lock.acquire(self.paths.lock_file)
        self.locked = True
        self.ledger = Ledger(self.paths.stages_json)           # what the last writer left, read under the lock
        if self.on_lock:
            self.on_lock(self.paths)

    def close(self) -> None:
        if self.locked:
            lock.release(self.paths.lock_file)
            self.locked = False

    def __enter__(self) -> "Runner":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _outputs(self, stage: Stage, paths: RunPaths) -> dict[str, Path]:
        return {a: getattr(paths, a) for a in stage.outputs(self.cfg)}

    def hashes(self, stage: Stage) -> tuple[str, str]:
        """(config hash, inputs hash) of the stage as it would run now."""
        return config_hash(getattr(self.cfg, stage.section)), inputs_hash(stage.inputs(self.paths, self.cfg))

    def up_to_date(self, stage: Stage) -> bool:
        return self.ledger.up_to_date(stage.name, *self.hashes(stage), self._outputs(stage, self.paths),
                                      settings(getattr(self.cfg, stage.section)))

    def why_stale(self, stage: Stage) -> list[str]:
        """Why the stage would run (a setting, an input file or an output that differs); empty if up to date."""
        if self.up_to_date(stage):
            return []
        section = getattr(self.cfg, stage.section)
        return self.ledger.why_stale(stage.name, config_hash(section), settings(section), stage.inputs(self.paths, self.cfg),
                                     self._outputs(stage, self.paths), self.paths.root)

    def stale_outputs(self, stage: Stage) -> list[Path]:
        """Outputs that exist although the stage is not up to date (what a run would replace)."""
        return [p for p in self._outputs(stage, self.paths).values() if p.exists() or p.is_symlink()]

    def execute(self, stage: Stage, force: bool = False) -> bool:
        """Run one stage unless it is up to date; True if it ran."""
        if not force and self.up_to_date(stage):
            log.info("stage %s is up to date: skipped", stage.name)
            made_by = self.ledger.code(stage.name)
            if made_by and made_by != code_version():
                log.warning("stage %s was made by sgpg %s, this is %s: kept, as its settings and inputs match "
                            "(--overwrite redoes it)", stage.name, made_by, code_version())
            self.skipped.append(stage.name)
            return False
        self.lock()
        if not force and self.up_to_date(stage):             # another writer finished it meanwhile
            self.skipped.append(stage.name)
            return False
        t0 = time.perf_counter()
        if stage.in_place(self.paths, self.cfg):
            self._record(stage, t0)
            return True
        staging = self.paths.staging(stage.name)
        _remove(staging)
        staging.mkdir(parents=True)
        bar = self.progress(stage.name) if self.progress else None
        try:
            stage.run(self.paths, RunPaths(staging), self.cfg, bar)
            self._move(stage, RunPaths(staging))
        except StageFailed:
            self._move(stage, RunPaths(staging), partial=True)
            raise
        finally:
            _remove(staging)
            if bar is not None and hasattr(bar, "close"):
                bar.close()
        self._record(stage, t0)
        return True

    def _move(self, stage: Stage, staged: RunPaths, partial: bool = False) -> None:
        self.ledger.drop(stage.name)
        for attr, dest in self._outputs(stage, self.paths).items():
            src = getattr(staged, attr)
            if not (src.exists() or src.is_symlink()):
                if partial:
                    continue
                raise RuntimeError(f"stage {stage.name} did not write its output {self.paths.rel(dest)}")
            dest.parent.mkdir(parents=True, exist_ok=True)
            _remove(dest)
            os.replace(src, dest)

    def _record(self, stage: Stage, t0: float) -> None:
        self.timings[stage.name] = time.perf_counter() - t0
        section = getattr(self.cfg, stage.section)
        self.ledger.complete(stage.name, *self.hashes(stage), self._outputs(stage, self.paths), self.timings[stage.name],
                             settings(section), stage.inputs(self.paths, self.cfg), code_version())

    def run(self, names: list[str], force: bool = False, on_failure=None) -> None:
        """Run the named stages in registry order; `on_failure(stage, exc)` before re-raising."""
        for stage in registry():
            if stage.name not in names:
                continue
            try:
                self.execute(stage, force)
            except Exception as exc:
                if on_failure:
                    on_failure(stage, exc)
                raise
