"""The five stages of a run, in order (each in its own module): scene, plan, fly, reconstruct, evaluate."""

from eval.pipeline.stage import Stage
from eval.stages import evaluate, fly, plan, reconstruct, scene

STAGES: tuple[Stage, ...] = (scene.STAGE, plan.STAGE, fly.STAGE, reconstruct.STAGE, evaluate.STAGE)
