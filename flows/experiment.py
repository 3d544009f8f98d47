"""``collabot run``: every episode of an experiment through the cached stage tasks, then the report.

With ``runner.kind: sequential`` the flow calls each episode's stage tasks itself, one episode
after another. Any other runner gets one submitted ``episode`` task per episode, so episodes run
at once on its workers while the stages inside an episode stay in order; each stage is still its
own cached task run, called from the episode task. Results are gathered in (task, episode) order
either way, so the report does not depend on the runner.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from prefect import flow, get_run_logger, task
from prefect.cache_policies import NO_CACHE

from collabot.artifacts import file_digest
from collabot.config import ExperimentConfig, StageOptions, TaskConfig
from collabot.provenance import write_provenance
from collabot.report import write_episode_report
from collabot.result import EpisodeResult
from collabot.scene import experiment_seeds
from collabot.vlm.providers import load_provider_config, provider_from_config
from flows.progress import Tracker, all_cached, results_in_order
from flows.runners import run_flow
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
from tasks.store import store_root


@dataclass(frozen=True)
class ExperimentOutcome:
    """What a run produced and how much of it was recomputed."""

    results: list[EpisodeResult]
    report_files: list[str]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def plan_episode(task_config: TaskConfig, stages: StageOptions, seed: int, object_seed: int | None,
                 call: StateCounter) -> dict[str, str]:
    """The cached stage tasks of one episode from its scene to its planned motion: their artifacts by stage."""
    paths = {"scene": call(build_scene, task_config, seed, object_seed)}
    paths["perception"] = call(perceive_object, paths["scene"], task_config.robot, stages.perception, stages.sim)
    checkpoint = file_digest(Path(stages.grasping.checkpoint)) if stages.grasping.source == "lognet" else ""
    paths["candidates"] = call(generate_grasp_candidates, paths["scene"], paths["perception"], stages.grasping,
                               task_config.num_candidates, checkpoint)
    provider = load_provider_config(Path(stages.selection.provider)) if stages.selection.provider else None
    paths["selection"] = call(select_grasps, paths["scene"], paths["perception"], paths["candidates"],
                              stages.selection, provider)
    paths["refine"] = call(refine_grasps, paths["scene"], paths["perception"], paths["candidates"],
                           paths["selection"], stages.grasping)
    paths["motion"] = call(plan_motion, paths["scene"], paths["refine"], paths["selection"], task_config.robot,
                           stages.planning, stages.sim, paths["perception"], paths["candidates"], stages.grasping)
    return paths


def use_store(store: str) -> None:
    """Point this process's stages at the flow's artifact store ``store``: a worker of a remote
    cluster does not share the flow's environment, and its stages must read and write the same files."""
    if store_root() != Path(store):
        os.environ["COLLABOT_ARTIFACTS"] = store


def _run_episode(config: ExperimentConfig, task_index: int, episode_index: int,
                 store: str) -> tuple[str, Counter[str]]:
    """Every stage task of one episode (and its visuals): the result's artifact and the stages' states."""
    use_store(store)
    entry, stages, call = config.tasks[task_index], config.stages, StateCounter()
    seed, object_seed = experiment_seeds(config.seed, task_index, episode_index, entry.instances)
    paths = plan_episode(entry.task, stages, seed, object_seed, call)
    paths["rollout"] = call(rollout_episode, paths["scene"], paths["motion"], entry.task.robot, stages.sim)
    result_path = call(summarize_episode, entry.task, stages, episode_index, paths)
    if episode_index < config.videos:
        call(record_visuals, entry.task, stages, paths, result_path, str(config.report_path / "episodes"))
    return result_path, call.states


# Not cached itself (its stages are) and not persisted: a rerun asks every stage again.
episode_task = task(_run_episode, name="episode", task_run_name="episode-{task_index}-{episode_index}",
                    cache_policy=NO_CACHE, persist_result=False)


@flow(name="experiment", flow_run_name="experiment-{config.name}", log_prints=True)
def experiment_flow(config: ExperimentConfig) -> ExperimentOutcome:
    """Run every episode of ``config`` (in turn, or at once on the flow's task runner) and report."""
    logger = get_run_logger()
    if config.stages.selection.provider:  # a missing key or SDK stops the run before anything is computed
        provider_from_config(load_provider_config(Path(config.stages.selection.provider)))
    store = str(store_root())
    keys = [(t, e) for t, entry in enumerate(config.tasks) for e in range(entry.episodes)]
    trackers = [Tracker(f"{config.name} {entry.task.name}", entry.episodes, "episodes") for entry in config.tasks]
    results, states = [], Counter()

    def finished(key: int, output: tuple[str, Counter[str]]) -> None:
        result_path, episode_states = output
        result = load_result(result_path)
        verdict = "success" if result.success else f"failed: {result.failure_category} ({result.failure_reason})"
        logger.info("%s episode %d (seed %d): %s", result.task, result.episode, result.seed, verdict)
        trackers[keys[key][0]].tick(all_cached(episode_states), f"episode {result.episode}: "
                             + ("success" if result.success else result.failure_category))

    if config.runner.kind == "sequential":  # each episode's stages in turn, reported as it ends
        outputs = []
        for key, (t, e) in enumerate(keys):
            outputs.append(_run_episode(config, t, e, store))
            finished(key, outputs[-1])
    else:  # every episode is submitted before the first is waited for
        outputs = results_in_order([episode_task.submit(config, t, e, store) for t, e in keys], finished)
    for result_path, episode_states in outputs:
        results.append(load_result(result_path))
        states.update(episode_states)
    files = write_episode_report(results, config.report_path, config.name, config.layout)
    files.append(write_provenance(config.report_path, {"experiment": config}))
    logger.info("task runs: %s", dict(states))
    return ExperimentOutcome(results, [str(f) for f in files], dict(states))


def run_experiment(config: ExperimentConfig) -> ExperimentOutcome:
    """``experiment_flow`` on the task runner and shared storage that ``config.runner`` names."""
    return run_flow(experiment_flow, config.runner, config)
