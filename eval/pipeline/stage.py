"""What a stage declares to the runner: its name, config section, inputs, outputs and `run`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from eval.config import RunConfig
from sgpg.contract.paths import RunPaths
from sgpg.errors import SgpgError


class StageFailed(SgpgError):
    """A stage ran and produced a result that is a failure (a crashed flight): its outputs are kept for
    inspection but not recorded as complete; the command exits 1."""


@dataclass(frozen=True)
class Stage:
    name: str
    section: str                                          # RunConfig field holding its config
    outputs: Callable[[RunConfig], tuple[str, ...]]       # RunPaths attribute names
    inputs: Callable[[RunPaths, RunConfig], list[Path]]
    run: Callable[..., None]                              # (src: RunPaths, out: RunPaths, cfg: RunConfig, progress)
    in_place: Callable[[RunPaths, RunConfig], bool] = lambda paths, cfg: False   # outputs already there (a linked scene)
