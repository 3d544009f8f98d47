"""``collabot run``: every episode of an experiment through the cached stage tasks, then the report.

With ``runner.kind: sequential`` the flow calls each episode's stage tasks itself, one episode
after another. Any other runner gets one submitted ``episode`` task per episode, so episodes run
at once on its workers while the stages inside an episode stay in order; each stage is still its
own cached task run, called from the episode task. Results are gathered in (task, episode) order
either way, so the report does not depend on the runner.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prefect import flow, get_run_logger, task
from prefect.cache_policies import NO_CACHE

from collabot.config import ExperimentConfig
from collabot.pipeline import EPISODE, Stage, episode_parameters, walk
from collabot.provenance import write_provenance
from collabot.report import write_episode_report
from collabot.report.html import write_html_report
from collabot.result import EpisodeResult
from collabot.store import ArtifactStore
from collabot.vlm.providers import load_provider_config, provider_from_config
from flows.progress import CACHED, Tracker, all_cached, results_in_order
from flows.runners import artifact_store, run_flow
from flows.states import StateCounter
from tasks.episode import STAGE_TASKS, load_result
from tasks.episode_memo import episode_key, read_memo, write_memo


@dataclass(frozen=True)
class ExperimentOutcome:
    """What a run produced and how much of it was recomputed."""

    results: list[EpisodeResult]
    report_files: list[str]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def cached_stages(store: ArtifactStore, call: StateCounter):
    """The walker's ``execute`` that runs each stage as its cached task on ``store``, counting states."""

    def execute(stage: Stage, inputs: dict[str, Any]) -> str:
        return call(STAGE_TASKS[stage.name], store, inputs)

    return execute


def _episode_run(config: ExperimentConfig, task_index: int, episode_index: int) -> dict[str, Any]:
    """The run parameters of one episode's stages, its visuals' report folder included."""
    entry = config.tasks[task_index]
    seed, object_seed = entry.episode_seeds(config.seed, task_index, episode_index)
    parameters = episode_parameters(entry.task, config.stages, seed, object_seed, episode_index)
    parameters["folder"] = str(config.report_path / "episodes")
    return parameters


def _visuals_wanted(config: ExperimentConfig, episode_index: int, success: bool) -> bool:
    return episode_index < config.videos or (config.failure_visuals and not success)


def remove_stale_visuals(config: ExperimentConfig, results: Sequence[EpisodeResult]) -> list[Path]:
    """Delete the sheets and videos under the report's ``episodes/`` that this run's episodes did
    not ask for (an earlier run's failure that now succeeds, a task since renamed or removed): the
    page shows an episode's sheet whenever its file exists, so a stale one showed an old failure's
    sheet on a success's card. Returns what was deleted."""
    wanted = {f"{r.task}-{r.episode}" for r in results if _visuals_wanted(config, r.episode, r.success)}
    folder = config.report_path / "episodes"
    stale = sorted(p for suffix in (".png", ".mp4") for p in folder.glob(f"*{suffix}") if p.stem not in wanted)
    for path in stale:
        path.unlink()
    return stale


def memoised_episode(config: ExperimentConfig, task_index: int, episode_index: int,
                     store: ArtifactStore) -> tuple[str, Counter[str]] | None:
    """The episode's result artifact from its memo (``tasks.episode_memo``), its stages counted as
    cached; None when it must go through its stage tasks (no intact memo, or visuals it lacks)."""
    paths = read_memo(store, episode_key(_episode_run(config, task_index, episode_index)))
    if paths is None or "result" not in paths:
        return None
    if "visuals" not in paths and _visuals_wanted(config, episode_index, load_result(paths["result"]).success):
        return None
    return paths["result"], Counter({CACHED: len(paths)})


def run_episode_stages(config: ExperimentConfig, task_index: int, episode_index: int,
                 store: ArtifactStore) -> tuple[str, Counter[str]]:
    """Every stage task of one episode (and its visuals): the result's artifact and the stages'
    states. The episode's memo is written after."""
    call = StateCounter(store)
    parameters = _episode_run(config, task_index, episode_index)
    execute = cached_stages(store, call)
    paths = walk(EPISODE, parameters, execute)
    if _visuals_wanted(config, episode_index, load_result(paths["result"]).success):
        walk(["visuals"], parameters, execute, paths)
    write_memo(store, episode_key(parameters), paths, call.states)
    return paths["result"], call.states


# Not cached itself (its stages are) and not persisted: a rerun asks every stage again.
episode_task = task(run_episode_stages, name="episode", task_run_name="episode-{task_index}-{episode_index}",
                    cache_policy=NO_CACHE, persist_result=False)

EpisodeOutput = tuple[str, Counter[str]]


def run_episodes(jobs: Sequence[tuple[ExperimentConfig, int, int]], store: ArtifactStore, sequential: bool,
                 finished: Callable[[int, EpisodeOutput], None]) -> list[EpisodeOutput]:
    """Every (experiment, task index, episode index) job's stages: one job after another in this
    process when ``sequential``, else one submitted ``episode`` task per job, all submitted before
    the first is waited for; a job with an intact memo is read from it, nothing submitted.
    ``finished(k, output)`` is called as job k ends; the outputs come back in job order either way."""
    memos = [memoised_episode(*job, store) for job in jobs]
    hits = sum(memo is not None for memo in memos)
    if hits:
        get_run_logger().info("%d of %d episodes read from their memo (no stage task asked)", hits, len(jobs))
    outputs: list[EpisodeOutput | None] = list(memos)
    for key, memo in enumerate(memos):
        if memo is not None:
            finished(key, memo)
    pending = [key for key, memo in enumerate(memos) if memo is None]
    if not sequential:
        futures = [episode_task.submit(*jobs[key], store) for key in pending]
        computed = results_in_order(futures, lambda k, output: finished(pending[k], output))
    else:
        computed = []
        for key in pending:
            computed.append(run_episode_stages(*jobs[key], store))
            finished(key, computed[-1])
    for key, output in zip(pending, computed, strict=True):
        outputs[key] = output
    return [output for output in outputs if output is not None]


@flow(name="experiment", flow_run_name="experiment-{config.name}", log_prints=True)
def experiment_flow(config: ExperimentConfig) -> ExperimentOutcome:
    """Run every episode of ``config`` (in turn, or at once on the flow's task runner) and report."""
    logger = get_run_logger()
    if config.stages.selection.provider:  # a missing key or SDK stops the run before anything is computed
        provider_from_config(load_provider_config(Path(config.stages.selection.provider)))
    store = artifact_store(config.runner)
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

    outputs = run_episodes([(config, t, e) for t, e in keys], store, config.runner.kind == "sequential", finished)
    for result_path, episode_states in outputs:
        results.append(load_result(result_path))
        states.update(episode_states)
    for path in remove_stale_visuals(config, results):
        logger.info("removed %s: no episode of this run asked for it", path)
    files = write_episode_report(results, config.report_path, config.name, config.layout,
                                 [entry.task for entry in config.tasks])
    files.append(write_provenance(config.report_path, {"experiment": config}))
    files.append(write_html_report(config.report_path))
    logger.info("task runs: %s", dict(states))
    return ExperimentOutcome(results, [str(f) for f in files], dict(states))


def run_experiment(config: ExperimentConfig) -> ExperimentOutcome:
    """``experiment_flow`` on the task runner and shared storage that ``config.runner`` names."""
    return run_flow(experiment_flow, config.runner, config)
