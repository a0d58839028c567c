"""`sgpg run`: scene -> plan -> fly -> reconstruct -> evaluate in one run folder. Wiring only.

Resumable: RUN/stages.json records for each finished stage the hash of its settings and of its
input files; a stage whose record still matches (same settings, same input bytes) and whose outputs
exist is skipped, unless `overwrite`. A failing stage leaves the earlier stages' outputs intact and
writes its reason into RUN/metrics.json (`status`: "failed at <stage>: <reason>").
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from sgpg.errors import SgpgError
from sgpg.files import dumps

log = logging.getLogger(__name__)

STAGES = ("scene", "plan", "fly", "reconstruct", "evaluate")


@dataclass(frozen=True)
class RunConfig:
    scene: str                          # built-in name or a scene folder
    proxy: str = "inter"
    planner: str = "sgpg"
    gsd_m: float = 0.02
    forward: float = 0.53
    side: float = 0.53
    camera: str = "p4rtk_sim"
    seed: int = 0
    rerun: bool = True
    clean_flight: bool = False
    compare_solver: bool = False
    dense_max_images: int | None = None
    overrides: dict = field(default_factory=dict)


def _hash_files(paths: list[Path]) -> str:
    h = hashlib.sha256()
    for p in paths:
        p = Path(p)
        h.update(str(p.name).encode())
        if p.is_file():
            with open(p, "rb") as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    h.update(chunk)
        else:
            h.update(b"<missing>")
    return h.hexdigest()


def _hash_settings(d: dict) -> str:
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()


class Run:
    def __init__(self, out: Path, cfg: RunConfig, overwrite: bool = False, progress=None):
        self.out, self.cfg, self.overwrite, self.progress = Path(out), cfg, overwrite, progress
        self.out.mkdir(parents=True, exist_ok=True)
        self.record_path = self.out / "stages.json"
        self.records = json.loads(self.record_path.read_text()) if self.record_path.is_file() else {}
        self.timings: dict[str, float] = {}
        self.skipped: list[str] = []

    # -- stage bookkeeping ---------------------------------------------------------------------
    def _inputs(self, stage: str) -> list[Path]:
        o = self.out
        return {"scene": [], "plan": [o / "scene" / "scene.json", o / "scene" / f"proxy_{self.cfg.proxy}.obj"],
                "fly": [o / "plan.json"], "reconstruct": [o / "flight" / "captures.json"],
                "evaluate": [o / "recon" / "summary.json", o / "recon" / "dense.ply"]}[stage]

    def _outputs(self, stage: str) -> list[Path]:
        o = self.out
        return {"scene": [o / "scene" / "scene.json"], "plan": [o / "plan.json"],
                "fly": [o / "flight" / "captures.json"], "reconstruct": [o / "recon" / "summary.json"],
                "evaluate": [o / "metrics.json"]}[stage]

    def _settings(self, stage: str) -> dict:
        c = asdict(self.cfg)
        keys = {"scene": ["scene", "seed"], "plan": ["proxy", "planner", "gsd_m", "forward", "side", "camera", "seed",
                                                   "compare_solver"],
                "fly": ["seed", "clean_flight"], "reconstruct": ["seed", "dense_max_images"], "evaluate": ["rerun"]}[stage]
        return {k: c[k] for k in keys} | {"overrides": c["overrides"].get(stage, {})}

    def up_to_date(self, stage: str) -> bool:
        rec = self.records.get(stage)
        if self.overwrite or rec is None or not all(p.exists() for p in self._outputs(stage)):
            return False
        return rec["settings"] == _hash_settings(self._settings(stage)) and \
            rec["inputs"] == _hash_files(self._inputs(stage))

    def _mark(self, stage: str) -> None:
        self.records[stage] = {"settings": _hash_settings(self._settings(stage)),
                               "inputs": _hash_files(self._inputs(stage)), "seconds": self.timings.get(stage),
                               "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}
        tmp = self.record_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.records, indent=1))
        os.replace(tmp, self.record_path)
        # later stages depend on this one: their records stay, but their input hashes will differ

    # -- stages ----------------------------------------------------------------------------------
    def _scene(self) -> None:
        from scenes.build import write_scene
        from scenes.catalog import SCENES, get_spec

        target = self.out / "scene"
        src = Path(self.cfg.scene)
        if self.cfg.scene in SCENES:
            if target.is_symlink():
                target.unlink()
            write_scene(get_spec(self.cfg.scene, self.cfg.seed), target, overwrite=True)
        elif (src / "scene.json").is_file():
            if target.is_symlink() or target.exists():
                if target.resolve() == src.resolve():
                    return
                shutil.rmtree(target) if target.is_dir() and not target.is_symlink() else target.unlink()
            os.symlink(src.resolve(), target, target_is_directory=True)
        else:
            raise SgpgError(f"scene {self.cfg.scene!r} is neither a built-in scene nor a folder with scene.json")

    def _plan(self) -> None:
        from sgpg.geometry_stage import GeometryConfig
        from sgpg.planner import PlanConfig, plan_to_dir

        c = self.cfg
        pc = PlanConfig(GeometryConfig(c.gsd_m, c.forward, c.side), camera=c.camera, proxy=c.proxy, planner=c.planner,
                        seed=c.seed, compare_solver="ortools" if c.compare_solver else None)
        plan_to_dir(self.out / "scene", pc, self.out, overwrite=True)

    def _fly(self) -> None:
        from sim.flight import FlightConfig, fly
        from sim.params import Realism

        cfg = FlightConfig(seed=self.cfg.seed, realism=Realism.clean() if self.cfg.clean_flight else Realism())
        s = fly(self.out, cfg, overwrite=True, progress=self._sub("fly"))
        if s.status != "ok":
            raise SgpgError(f"flight {s.status} at {s.crash_location} after {s.captures} captures")

    def _reconstruct(self) -> None:
        from eval.dense import DenseConfig
        from eval.stages import ReconstructConfig, reconstruct_run

        cfg = ReconstructConfig(dense=DenseConfig(max_images=self.cfg.dense_max_images))
        reconstruct_run(self.out, cfg, progress=self._sub("reconstruct"))

    def _evaluate(self) -> None:
        from eval.report import write_report
        from eval.stages import evaluate_run

        evaluate_run(self.out, recording=self.cfg.rerun)
        write_report(self.out)

    def _sub(self, stage):
        if not self.progress:
            return None
        return lambda i, n, label="": self.progress(i, n, f"{stage}: {label}")

    def execute(self, until: str = "evaluate") -> dict:
        funcs = {"scene": self._scene, "plan": self._plan, "fly": self._fly, "reconstruct": self._reconstruct,
                 "evaluate": self._evaluate}
        for k, stage in enumerate(STAGES[: STAGES.index(until) + 1]):
            if self.up_to_date(stage):
                log.info("stage %s is up to date: skipped", stage)
                self.skipped.append(stage)
                continue
            if self.progress:
                self.progress(k, len(STAGES), stage)
            t0 = time.perf_counter()
            try:
                funcs[stage]()
            except Exception as exc:
                self._fail(stage, exc)
                raise
            self.timings[stage] = time.perf_counter() - t0
            self._mark(stage)
        return self.metrics()

    def _fail(self, stage: str, exc: Exception) -> None:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        m = self.metrics() if (self.out / "metrics.json").is_file() else {}
        m["status"] = f"failed at {stage}: {reason}"
        (self.out / "metrics.json").write_text(dumps(m))
        self.records.pop(stage, None)
        self.record_path.write_text(json.dumps(self.records, indent=1))
        log.error("stage %s failed: %s", stage, reason)

    def metrics(self) -> dict:
        p = self.out / "metrics.json"
        return json.loads(p.read_text()) if p.is_file() else {}


def run_all(out: Path, cfg: RunConfig, overwrite: bool = False, progress=None, until: str = "evaluate") -> Run:
    r = Run(out, cfg, overwrite, progress)
    r.execute(until)
    return r
