"""``collabot run configs/baselines/dp.yaml``: the Diffusion Policy baseline of Table III.

1. **Demonstrations.** Per task, CollaBot (the experiment's stages) is the expert: attempt ``a``
   plans on a fresh scene (seed from ``SeedSequence([seed, task, a, 1])``, never an evaluation
   scene) and its rollout is recorded. The first ``demos_per_task`` successes in attempt order
   are kept, or as many as ``max_attempts_per_task`` attempts gave; attempts are submitted
   ``workers`` at a time, so the kept set does not depend on the runner.
2. **Training.** One policy per task on that task's demonstrations file (in the artifact store),
   the tasks' trainings side by side on the runner's workers.
3. **Evaluation.** Every episode of the experiment (the same scenes, seeds and checks as
   CollaBot's Table III run) in closed loop, for ``time_limit_factor`` × the task's longest
   demonstration.

Every stage is a cached task, so a rerun recomputes nothing and a longer demonstration target
reuses the attempts already made.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from prefect import Task, flow, get_run_logger, task
from prefect.cache_policies import NO_CACHE

from collabot.baselines.demonstrations import DemoAttempt, demonstration_bytes, read_demonstrations
from collabot.baselines.task_policy import PolicyEpisode
from collabot.config import DiffusionBaselineConfig
from collabot.pipeline import episode_parameters, walk
from collabot.provenance import write_provenance
from collabot.report.dp_baseline import write_dp_report
from collabot.report.html import write_html_report
from collabot.scene import Scene
from collabot.store import ArtifactStore, load
from flows.experiment import cached_stages
from flows.progress import Tracker, all_cached, results_in_order
from flows.runners import artifact_store, run_flow
from flows.states import StateCounter
from tasks.diffusion_baseline import (
    TrainedPolicy,
    evaluate_episode,
    load_attempt,
    load_episode,
    record_demonstration,
    train_diffusion_policy,
)


@dataclass(frozen=True)
class BaselineOutcome:
    """What a baseline run produced: per task its attempts, training and episodes, and the task-run states."""

    attempts: dict[str, list[DemoAttempt]]
    trained: dict[str, TrainedPolicy]
    episodes: list[PolicyEpisode]
    report_files: list[str]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def demonstration_seed(seed: int, task_index: int, attempt: int) -> int:
    """The scene seed of a demonstration attempt (disjoint from the experiment's episode seeds)."""
    return int(np.random.SeedSequence([seed, task_index, attempt, 1]).generate_state(1)[0])


PLANNED = ("scene", "perception", "candidates", "numbered", "selection", "refine", "motion")
"""The pipeline's stages an expert attempt runs before its plan is recorded (no rollout of its own)."""


def _attempt(config: DiffusionBaselineConfig, task_index: int, attempt: int,
             store: ArtifactStore) -> tuple[str, Counter, str]:
    """Plan (cached experiment stages) and record one expert attempt: its artifact, the stages' states
    and the scene's artifact."""
    experiment, call = config.experiment, StateCounter(store)
    entry = experiment.tasks[task_index]
    seed = demonstration_seed(experiment.seed, task_index, attempt)
    paths = walk(PLANNED, episode_parameters(entry.task, experiment.stages, seed, None), cached_stages(store, call))
    path = call(record_demonstration, store, entry.task, experiment.stages, paths["scene"], paths["motion"],
                config.demonstrations.control_hz)
    return path, call.states, paths["scene"]


def _evaluate(config: DiffusionBaselineConfig, task_index: int, episode: int, policy_path: str, duration_s: float,
              store: ArtifactStore) -> tuple[str, Counter]:
    experiment, call = config.experiment, StateCounter(store)
    entry = experiment.tasks[task_index]
    seed, object_seed = entry.episode_seeds(experiment.seed, task_index, episode)
    scene = walk(["scene"], episode_parameters(entry.task, experiment.stages, seed, object_seed, episode),
                 cached_stages(store, call))["scene"]
    path = call(evaluate_episode, store, policy_path, scene, entry.task, experiment.stages, episode, duration_s,
                config.demonstrations.control_hz)
    return path, call.states


def _train(config: DiffusionBaselineConfig, demonstrations_path: str, store: ArtifactStore) -> tuple[str, Counter]:
    call = StateCounter(store)
    return call(train_diffusion_policy, store, demonstrations_path, config.policy, config.training), call.states


# Not cached themselves (their stages are), so a rerun asks every stage again.
attempt_task = task(_attempt, name="demonstration-attempt", cache_policy=NO_CACHE, persist_result=False,
                    task_run_name="attempt-{task_index}-{attempt}")
train_task = task(_train, name="policy-training", cache_policy=NO_CACHE, persist_result=False)
evaluate_task = task(_evaluate, name="policy-episode", cache_policy=NO_CACHE, persist_result=False,
                     task_run_name="policy-episode-{task_index}-{episode}")


def _run_all(step: Task, parallel: bool, calls: list[tuple], finished: Callable[[int, tuple], None]) -> list:
    """``step`` on every argument tuple, in order: all submitted before the first is waited for on a
    parallel runner, called one after another (no task run of its own) on a sequential one.
    ``finished`` sees each output (its second item: the stages' states) as soon as it is done."""
    if not parallel:
        outputs = []
        for index, args in enumerate(calls):
            outputs.append(step.fn(*args))
            finished(index, outputs[-1])
        return outputs
    return results_in_order([step.submit(*args) for args in calls], finished)


@flow(name="dp-baseline", flow_run_name="dp-baseline-{config.name}", log_prints=True)
def dp_baseline_flow(config: DiffusionBaselineConfig) -> BaselineOutcome:
    """Demonstrations, one policy per task, closed-loop evaluation, report."""
    logger = get_run_logger()
    store, states = artifact_store(config.runner), Counter()
    parallel = config.runner.kind != "sequential"
    batch = (config.runner.workers or 2) if parallel else 1
    options = config.demonstrations
    attempts: dict[str, list[DemoAttempt]] = {}
    demo_files: dict[str, str] = {}
    longest: dict[str, float] = {}  # the task's longest kept demonstration [s]
    for t, entry in enumerate(config.experiment.tasks):
        name, made, kept = entry.task.name, [], []
        tracker = Tracker(f"{config.name} {name} expert attempts", options.max_attempts_per_task, "attempts")
        while len(kept) < options.demos_per_task and len(made) < options.max_attempts_per_task:
            indices = range(len(made), min(len(made) + batch, options.max_attempts_per_task))
            outputs = _run_all(attempt_task, parallel, [(config, t, a, store) for a in indices],
                               lambda _, output, tick=tracker.tick: tick(all_cached(output[1])))
            for path, attempt_states, scene_path in outputs:
                states.update(attempt_states)
                made.append(load_attempt(path))
                if made[-1].success and len(kept) < options.demos_per_task:
                    kept.append((made[-1].file, scene_path))
        tracker.close()
        attempts[name] = made
        logger.info("%s: %d demonstrations from %d expert attempts", name, len(kept), len(made))
        if not kept:
            logger.warning("%s: no expert attempt succeeded; no policy is trained for it", name)
            continue
        # the bases' placements come from the scenes (the one record of them every file agrees with)
        demos = [replace(demo, placement=load(scene_path, Scene).value.base_poses)
                 for file, scene_path in kept for demo in read_demonstrations(file)]
        longest[name] = max(demo.steps for demo in demos) / options.control_hz
        demo_files[name] = store.write_blob("demonstrations", demonstration_bytes(demos, options.control_hz), ".h5")
    names = list(demo_files)
    tracker = Tracker(f"{config.name} policies", len(names), "trainings")
    outputs = _run_all(train_task, parallel, [(config, demo_files[name], store) for name in names],
                       lambda i, output: tracker.tick(all_cached(output[1]), names[i]))
    trained: dict[str, TrainedPolicy] = {}
    policy_paths: dict[str, str] = {}  # the training stages' artifacts, what evaluation is keyed on
    for name, (policy_path, train_states) in zip(names, outputs, strict=True):
        states.update(train_states)
        policy_paths[name], trained[name] = policy_path, load(policy_path, TrainedPolicy).value
        summary = trained[name].summary
        logger.info("%s: trained %d epochs on %d windows in %.0f s (%s), final loss %.4f", name, summary.epochs,
                    summary.windows, summary.seconds, summary.device, summary.losses[-1])
    keys = []
    for t, entry in enumerate(config.experiment.tasks):
        if entry.task.name not in trained:
            continue
        limit = config.evaluation.time_limit_factor * longest[entry.task.name]
        keys += [(t, e, policy_paths[entry.task.name], limit) for e in range(entry.episodes)]
    tracker = Tracker(f"{config.name} policy episodes", len(keys), "episodes")
    outputs = _run_all(evaluate_task, parallel, [(config, t, e, path, limit, store) for t, e, path, limit in keys],
                       lambda _, output: tracker.tick(all_cached(output[1])))
    episodes = []
    for path, episode_states in outputs:
        states.update(episode_states)
        episodes.append(load_episode(path))
        result = episodes[-1]
        verdict = "success" if result.success else f"failed: {result.failure_category} ({result.failure_reason})"
        logger.info("%s episode %d (seed %d): %s", result.task, result.episode, result.seed, verdict)
    files = write_dp_report(config, attempts, {n: p.summary for n, p in trained.items()}, episodes)
    files.append(write_provenance(config.report_path, {"dp_baseline": config}))
    files.append(write_html_report(config.report_path))
    logger.info("task runs: %s", dict(states))
    return BaselineOutcome(attempts, trained, episodes, [str(f) for f in files], dict(states))


def run_dp_baseline(config: DiffusionBaselineConfig) -> BaselineOutcome:
    """``dp_baseline_flow`` on the task runner and shared storage that ``config.runner`` names."""
    return run_flow(dp_baseline_flow, config.runner, config)

