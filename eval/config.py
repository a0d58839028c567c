"""The one config tree of a run: `RunConfig{scene, plan, flight, reconstruct, evaluate}`, made of the
stages' own frozen dataclasses. Every default is written once, in the dataclass that owns it, with
its documentation (sgpg.options); the command line is generated from this tree (eval.cli), and each
stage's ledger hash is the hash of its own section.
"""

from __future__ import annotations

from dataclasses import dataclass

from eval.reconstruction.dense import DenseConfig
from eval.reconstruction.sfm import SfMConfig
from eval.scoring.metrics import MetricsConfig
from scenes.config import SceneConfig
from sgpg.mission.config import MissionConfig
from sgpg.options import opt
from sgpg.plan.planner import PlanConfig
from sim.config import FlightConfig


@dataclass(frozen=True)
class PlanStageConfig:
    planner: PlanConfig = opt(factory=PlanConfig, help="the planner")
    recording: bool = opt(False, "also write RUN/plan.rrd, a rerun recording of the planner's geometry and route",
                          flag="plan-recording")
    mission: MissionConfig = opt(factory=MissionConfig, help="mission files (heights, client limits, photo delay)")


@dataclass(frozen=True)
class ReconstructConfig:
    sfm: SfMConfig = opt(factory=SfMConfig, help="structure from motion (pycolmap)")
    dense: DenseConfig = opt(factory=DenseConfig, help="dense stereo and fusion")


@dataclass(frozen=True)
class EvaluateConfig:
    metrics: MetricsConfig = opt(factory=MetricsConfig, help="precision / recall against the GT")
    recording: bool = opt(False, "write RUN/run.rrd, a rerun recording of the whole run", flag="rerun")


@dataclass(frozen=True)
class RunConfig:
    scene: SceneConfig = opt(factory=SceneConfig, help="scene")
    plan: PlanStageConfig = opt(factory=PlanStageConfig, help="plan")
    flight: FlightConfig = opt(factory=FlightConfig, help="flight")
    reconstruct: ReconstructConfig = opt(factory=ReconstructConfig, help="reconstruction")
    evaluate: EvaluateConfig = opt(factory=EvaluateConfig, help="evaluation")


SECTIONS = ("scene", "plan", "flight", "reconstruct", "evaluate")

# one flag sets several seeds: the seeds of every stage a command runs
SEEDS = {"scene": "scene.seed", "plan": "plan.planner.seed", "flight": "flight.seed"}
