"""The episode pipeline: its stage functions, the table that declares them, and the runner that walks it."""

from collabot.pipeline.table import EPISODE, STAGE, STAGES, Stage
from collabot.pipeline.walk import episode_parameters, run_episode, run_stage, stage_inputs, walk

__all__ = ["EPISODE", "STAGE", "STAGES", "Stage", "episode_parameters", "run_episode", "run_stage", "stage_inputs",
           "walk"]
