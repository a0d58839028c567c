"""Every file and folder of a run directory, named once (docs/ARCHITECTURE.md, "Run directory").

Stages, the harness, the report and the recording ask `RunPaths` for a path instead of spelling it
out, so that the layout is defined here and nowhere else. `inside()` is the one check that a path
read from a file (an image name in captures.json, a mesh in scene.json) stays inside its folder.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from sgpg.errors import InputError


@dataclass(frozen=True)
class RunPaths:
    root: Path

    def __post_init__(self):
        object.__setattr__(self, "root", Path(self.root))

    # -- scene ---------------------------------------------------------------------------------
    @property
    def scene(self) -> Path:
        return self.root / "scene"

    @property
    def scene_json(self) -> Path:
        return self.scene / "scene.json"

    # -- plan ----------------------------------------------------------------------------------
    @property
    def plan_json(self) -> Path:
        return self.root / "plan.json"

    @property
    def mission(self) -> Path:
        return self.root / "mission"

    @property
    def plan_png(self) -> Path:
        return self.root / "plan.png"

    @property
    def planning(self) -> Path:
        """What the plan stage saves for later stages: the planner's geometry and the flight polyline."""
        return self.root / "planning"

    @property
    def plan_geometry(self) -> Path:
        return self.planning / "geometry.npz"

    @property
    def flight_polyline(self) -> Path:
        return self.planning / "flight_polyline.npz"

    @property
    def plan_timings(self) -> Path:
        """The planner's wall-clock seconds (kept out of plan.json, which the same inputs make byte-identical)."""
        return self.planning / "timings.json"

    @property
    def plan_rrd(self) -> Path:
        return self.root / "plan.rrd"

    # -- flight --------------------------------------------------------------------------------
    @property
    def flight(self) -> Path:
        return self.root / "flight"

    @property
    def images(self) -> Path:
        return self.flight / "images"

    @property
    def captures_json(self) -> Path:
        return self.flight / "captures.json"

    @property
    def telemetry_csv(self) -> Path:
        return self.flight / "telemetry.csv"

    @property
    def flight_summary(self) -> Path:
        return self.flight / "summary.json"

    # -- reconstruction ------------------------------------------------------------------------
    @property
    def recon(self) -> Path:
        return self.root / "recon"

    @property
    def sparse(self) -> Path:
        return self.recon / "sparse"

    @property
    def dense_ply(self) -> Path:
        return self.recon / "dense.ply"

    @property
    def recon_summary(self) -> Path:
        return self.recon / "summary.json"

    @property
    def colmap_log(self) -> Path:
        return self.recon / "colmap.log"

    @property
    def database(self) -> Path:
        return self.recon / "database.db"

    # -- evaluation ----------------------------------------------------------------------------
    @property
    def metrics_json(self) -> Path:
        return self.root / "metrics.json"

    @property
    def evaluation(self) -> Path:
        """What evaluation saves for the report and the recording (distances it already computed)."""
        return self.root / "evaluation"

    @property
    def distances(self) -> Path:
        return self.evaluation / "distances.npz"

    @property
    def report_md(self) -> Path:
        return self.root / "report.md"

    @property
    def report_png(self) -> Path:
        return self.root / "report.png"

    @property
    def recording(self) -> Path:
        return self.root / "run.rrd"

    # -- bookkeeping ---------------------------------------------------------------------------
    @property
    def stages_json(self) -> Path:
        return self.root / "stages.json"

    @property
    def log_file(self) -> Path:
        return self.root / "sgpg.log"

    def staging(self, stage: str) -> Path:
        """The temporary folder a stage writes into before its outputs are moved into place."""
        return self.root / f".staging-{stage}"

    def rel(self, path: Path) -> str:
        return os.path.relpath(path, self.root)

    def rebased(self, root: Path) -> "RunPaths":
        return RunPaths(root)


def inside(folder: Path, name: str, what: str = "path") -> Path:
    """`folder / name`, refused unless it is a relative path that stays inside `folder`."""
    if not isinstance(name, str) or not name:
        raise InputError(f"{what} must be a non-empty relative path, got {name!r}")
    p = Path(name)
    if p.is_absolute() or ".." in p.parts:
        raise InputError(f"{what} {name!r} leaves its folder {folder}")
    return Path(folder) / p
