"""Walking the stage table: one stage run against an artifact store, and a whole episode in process.

``run_stage`` is what every cached Prefect task of ``tasks/`` calls and what the in-process
runner calls directly, so an episode run by ``collabot episode`` and one run by a flow execute the
same code on the same artifacts; only the caching (and where it runs) differs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from collabot.artifacts import file_digest
from collabot.errors import StageFailure, TransientFailure
from collabot.lognet.shipped import episode_checkpoint
from collabot.pipeline.options import StageOptions
from collabot.pipeline.table import EPISODE, STAGE, Stage
from collabot.result import EpisodeResult
from collabot.scene.options import TaskConfig
from collabot.store import ArtifactStore, load
from collabot.vlm.providers import load_provider_config

Execute = Callable[[Stage, dict[str, Any]], str]
"""Runs one stage on its resolved inputs and returns its artifact's path (directly, or as a cached task)."""


def episode_parameters(task: TaskConfig, stages: StageOptions, seed: int, object_seed: int | None,
                       episode: int = 0, video: str | None = None) -> dict[str, Any]:
    """The run parameters the episode's stages read (the table's non-stage sources)."""
    grasping = stages.grasping
    return {
        "task": task, "stages": stages, "seed": seed, "object_seed": object_seed, "episode": episode,
        "video": video,
        "provider": load_provider_config(Path(stages.selection.provider)) if stages.selection.provider else None,
        "checkpoint": file_digest(episode_checkpoint(grasping)) if grasping.source == "lognet" else "",
    }


def stage_inputs(stage: Stage, parameters: dict[str, Any], paths: dict[str, str]) -> dict[str, Any]:
    """The stage's inputs by parameter: earlier stages' artifact paths and the run parameters they name."""
    inputs = {}
    for name, source in stage.inputs.items():
        if source in STAGE:
            if source not in paths:
                raise KeyError(f"stage {stage.name} needs stage {source}, which has not run")
            inputs[name] = paths[source]
        else:
            head, _, field = source.partition(".")
            inputs[name] = getattr(parameters[head], field) if field else parameters[head]
    return inputs


def run_stage(stage: Stage, store: ArtifactStore, inputs: dict[str, Any]) -> str:
    """Run ``stage`` on ``inputs`` (artifact inputs as paths) and store its output; an upstream failure
    is stored again for this stage unless it takes failures."""
    artifacts = {name: load(inputs[name], STAGE[source].output) for name, source in stage.inputs.items()
                 if source in STAGE}
    if not stage.failures:
        passed = store.pass_failure(stage.name, *artifacts.values())
        if passed is not None:
            return passed
        artifacts = {name: item.value for name, item in artifacts.items()}
    values = {**inputs, **artifacts}
    if stage.images:
        values["store_image"] = lambda data, suffix: store.write_blob(stage.images, data, suffix)
    return store.run(stage.name, lambda: stage.fn(**values))


def walk(names: Iterable[str], parameters: dict[str, Any], execute: Execute,
         paths: dict[str, str] | None = None) -> dict[str, str]:
    """Run the named stages in order (after those already in ``paths``): their artifacts by stage."""
    paths = dict(paths or {})
    for name in names:
        stage = STAGE[name]
        paths[name] = execute(stage, stage_inputs(stage, parameters, paths))
    return paths


def run_episode(task: TaskConfig, stages: StageOptions, seed: int, store: ArtifactStore, episode: int = 0,
                video: Path | None = None, progress: Callable[[str], None] | None = None,
                object_seed: int | None = None) -> EpisodeResult:
    """Every stage of one episode in this process, uncached (``object_seed``: the shared object
    instance, as ``sample_scene``); the artifacts go to ``store``, as a flow's would."""

    def execute(stage: Stage, inputs: dict[str, Any]) -> str:
        if progress is not None:
            progress(stage.name)
        try:
            return run_stage(stage, store, inputs)
        except TransientFailure as failure:  # this run's failure row; nothing here is cached anyway
            return store.store_failure(stage.name, StageFailure(failure.category, failure.reason))

    parameters = episode_parameters(task, stages, seed, object_seed, episode, str(video) if video else None)
    paths = walk(EPISODE, parameters, execute)
    return load(paths["result"], EpisodeResult).value
