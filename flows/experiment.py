"""``collabot run``: every episode of an experiment through the cached stage tasks, then the report."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from prefect import flow, get_run_logger

from collabot.artifacts import file_digest
from collabot.config import ExperimentConfig, TaskConfig
from collabot.provenance import write_provenance
from collabot.report import write_episode_report
from collabot.result import EpisodeResult
from collabot.scene import episode_seed, instance_seed
from collabot.vlm.providers import load_provider_config, provider_from_config
from flows.states import StateCounter
from tasks.episode import (
    build_scene,
    generate_grasp_candidates,
    load_result,
    perceive_object,
    plan_motion,
    record_visuals,
    refine_grasps,
    rollout_episode,
    select_grasps,
    summarize_episode,
)


@dataclass(frozen=True)
class ExperimentOutcome:
    """What a run produced and how much of it was recomputed."""

    results: list[EpisodeResult]
    report_files: list[str]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def _episode(call: StateCounter, task: TaskConfig, config: ExperimentConfig, seed: int, index: int,
             object_seed: int | None, paths: dict[str, str]) -> str:
    """Every stage task of one episode; ``paths`` receives each stage's artifact."""
    stages = config.stages
    paths["scene"] = call(build_scene, task, seed, object_seed)
    paths["perception"] = call(perceive_object, paths["scene"], task.robot, stages.perception, stages.sim)
    checkpoint = file_digest(Path(stages.grasping.checkpoint)) if stages.grasping.source == "lognet" else ""
    paths["candidates"] = call(generate_grasp_candidates, paths["scene"], paths["perception"], stages.grasping,
                               task.num_candidates, checkpoint)
    provider = load_provider_config(Path(stages.selection.provider)) if stages.selection.provider else None
    paths["selection"] = call(select_grasps, paths["scene"], paths["perception"], paths["candidates"],
                              stages.selection, provider)
    paths["refine"] = call(refine_grasps, paths["scene"], paths["perception"], paths["candidates"],
                           paths["selection"], stages.grasping)
    paths["motion"] = call(plan_motion, paths["scene"], paths["refine"], paths["selection"], task.robot,
                           stages.planning, stages.sim, paths["perception"], paths["candidates"], stages.grasping)
    paths["rollout"] = call(rollout_episode, paths["scene"], paths["motion"], task.robot, stages.sim)
    return call(summarize_episode, task, stages, index, paths)


@flow(name="experiment", flow_run_name="experiment-{config.name}", log_prints=True)
def run_experiment(config: ExperimentConfig) -> ExperimentOutcome:
    """Run every episode of ``config`` (sequentially: physics and planning share 2 cores) and report."""
    logger = get_run_logger()
    if config.stages.selection.provider:  # a missing key or SDK stops the run before anything is computed
        provider_from_config(load_provider_config(Path(config.stages.selection.provider)))
    call = StateCounter()
    results = []
    for task_index, entry in enumerate(config.tasks):
        for episode_index in range(entry.episodes):
            seed = episode_seed(config.seed, task_index, episode_index)
            object_seed = (instance_seed(config.seed, task_index, episode_index % entry.instances)
                           if entry.instances else None)
            paths: dict[str, str] = {}
            result_path = _episode(call, entry.task, config, seed, episode_index, object_seed, paths)
            result = load_result(result_path)
            if episode_index < config.videos:
                call(record_visuals, entry.task, config.stages, paths, result_path,
                     str(config.report_path / "episodes"))
            results.append(result)
            verdict = "success" if result.success else f"failed: {result.failure_category} ({result.failure_reason})"
            logger.info("%s episode %d (seed %d): %s", entry.task.name, episode_index, seed, verdict)
    files = write_episode_report(results, config.report_path, config.name, config.layout)
    files.append(write_provenance(config.report_path, {"experiment": config}))
    logger.info("task runs: %s", dict(call.states))
    return ExperimentOutcome(results, [str(f) for f in files], dict(call.states))
