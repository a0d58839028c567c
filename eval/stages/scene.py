"""Scene stage: RUN/scene is generated (a built-in scene), imported (a mesh file) or linked (an
existing scene folder elsewhere; the link is replaced when the source changes)."""

from __future__ import annotations

import os
from pathlib import Path

from eval.pipeline.stage import Stage
from scenes.config import build_scene, scene_kind
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import SceneRecord


def inputs(paths: RunPaths, cfg) -> list[Path]:
    src = Path(cfg.scene.source)
    return [src] if scene_kind(cfg.scene.source) == "mesh" else []


def in_place(paths: RunPaths, cfg) -> bool:
    """The source is the run's own scene folder (already there, nothing to link)."""
    src = Path(cfg.scene.source)
    return src.is_dir() and paths.scene.exists() and src.resolve() == paths.scene.resolve() and not paths.scene.is_symlink()


def run(src: RunPaths, out: RunPaths, cfg, progress) -> None:
    kind = scene_kind(cfg.scene.source)
    if kind == "folder":
        folder = Path(cfg.scene.source).resolve()
        SceneRecord.from_folder(folder)          # validated before it is linked
        os.symlink(folder, out.scene, target_is_directory=True)
        return
    build_scene(cfg.scene, out.scene, overwrite=True, progress=progress)


STAGE = Stage("scene", "scene", lambda cfg: ("scene",), inputs, run, in_place)
