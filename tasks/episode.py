"""One cached Prefect task per stage of the pipeline table (``collabot.pipeline.table``).

Each task runs its stage through ``collabot.pipeline.run_stage`` against the artifact store it is
given; its cache key is the stage's name and version and the canonical form of its declared inputs
(artifacts by digest, configs by value), never the store's location.
"""

from __future__ import annotations

from typing import Any

from prefect import Task, task

from collabot.pipeline import STAGES, Stage, run_stage
from collabot.result import EpisodeResult
from collabot.store import ArtifactStore, load
from tasks.cache import cached_task_options


def _stage_task(stage: Stage) -> Task[[ArtifactStore, dict[str, Any]], str]:
    def run(store: ArtifactStore, inputs: dict[str, Any]) -> str:
        return run_stage(stage, store, inputs)

    run.__name__ = run.__qualname__ = stage.task_name.replace("-", "_")
    run.__doc__ = stage.fn.__doc__
    run_name = f"{stage.task_name}-{{inputs[seed]}}" if "seed" in stage.inputs else stage.task_name
    return task(run, name=stage.task_name, task_run_name=run_name, **cached_task_options(stage.name, stage.version))


STAGE_TASKS: dict[str, Task[[ArtifactStore, dict[str, Any]], str]] = {stage.name: _stage_task(stage)
                                                                      for stage in STAGES}
"""The cached task of every stage, by stage name."""


def load_result(path: str) -> EpisodeResult:
    """Read a stored EpisodeResult."""
    return load(path, EpisodeResult).value
