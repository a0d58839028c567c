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
class _Folder:
    root: Path

    def __post_init__(self):
        object.__setattr__(self, "root", Path(self.root))

    def rel(self, path: Path) -> str:
        return os.path.relpath(path, self.root)


class SceneFiles(_Folder):
    """A scene folder (RUN/scene, or one made by `sgpg scene` anywhere)."""

    @property
    def scene_json(self) -> Path:
        return self.root / "scene.json"


class FlightFiles(_Folder):
    """A flight folder (RUN/flight): what the simulator writes, wherever it is told to."""

    @property
    def images(self) -> Path:
        return self.root / "images"

    @property
    def depth_debug(self) -> Path:
        return self.root / "depth_debug"

    @staticmethod
    def image_name(k: int) -> str:
        """The k-th photograph's name relative to the flight folder, as captures.json lists it."""
        return f"images/{k:04d}.png"

    def depth_file(self, k: int) -> Path:
        return self.depth_debug / f"{k:04d}.npy"

    @property
    def captures_json(self) -> Path:
        return self.root / "captures.json"

    @property
    def telemetry_csv(self) -> Path:
        return self.root / "telemetry.csv"

    @property
    def gcp_json(self) -> Path:
        """Ground control: surveyed targets and their marks in the photographs (only when some were laid)."""
        return self.root / "gcp.json"

    @property
    def summary(self) -> Path:
        return self.root / "summary.json"


class ReconFiles(_Folder):
    """A reconstruction folder (RUN/recon)."""

    @property
    def sparse(self) -> Path:
        return self.root / "sparse"

    @property
    def dense_ply(self) -> Path:
        return self.root / "dense.ply"

    @property
    def summary(self) -> Path:
        return self.root / "summary.json"

    @property
    def colmap_log(self) -> Path:
        return self.root / "colmap.log"

    @property
    def database(self) -> Path:
        return self.root / "database.db"


@dataclass(frozen=True)
class RunPaths(_Folder):

    # -- scene ---------------------------------------------------------------------------------
    @property
    def scene(self) -> Path:
        return self.root / "scene"

    @property
    def scene_json(self) -> Path:
        return SceneFiles(self.scene).scene_json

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

    def mission_flight(self, file_name: str) -> Path:
        """Where `sgpg fly --mission FILE` writes the flight of one mission file (not a stage's output)."""
        return self.root / "mission_flights" / Path(file_name).stem

    # -- flight --------------------------------------------------------------------------------
    @property
    def flight(self) -> Path:
        return self.root / "flight"

    @property
    def flight_files(self) -> FlightFiles:
        return FlightFiles(self.flight)

    @property
    def images(self) -> Path:
        return self.flight_files.images

    @property
    def captures_json(self) -> Path:
        return self.flight_files.captures_json

    @property
    def telemetry_csv(self) -> Path:
        return self.flight_files.telemetry_csv

    @property
    def flight_summary(self) -> Path:
        return self.flight_files.summary

    @property
    def gcp_json(self) -> Path:
        return self.flight_files.gcp_json

    # -- reconstruction ------------------------------------------------------------------------
    @property
    def recon(self) -> Path:
        return self.root / "recon"

    @property
    def recon_files(self) -> ReconFiles:
        return ReconFiles(self.recon)

    @property
    def sparse(self) -> Path:
        return self.recon_files.sparse

    @property
    def dense_ply(self) -> Path:
        return self.recon_files.dense_ply

    @property
    def recon_summary(self) -> Path:
        return self.recon_files.summary

    @property
    def colmap_log(self) -> Path:
        return self.recon_files.colmap_log

    @property
    def database(self) -> Path:
        return self.recon_files.database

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

    @property
    def lock_file(self) -> Path:
        """Held (flock) by the one process writing into the folder; its text names the holder."""
        return self.root / ".sgpg.lock"

    def staging(self, stage: str) -> Path:
        """The temporary folder a stage writes into before its outputs are moved into place."""
        return self.root / f".staging-{stage}"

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
