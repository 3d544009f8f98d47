"""``collabot run configs/experiments/robustness.yaml``: a study over one base experiment.

An ablation, a robustness study and a team-size study are the same job: run the base experiment
and each variant (the base changed by ``--set``-style overrides) on the same seeded episodes, then
compare the rows. Every (variant, task, episode) is one ``episode`` task submitted at once on the
runner, so the pool stays full across variants; each stage inside is its own cached task, so a
variant recomputes only the stages its overrides reach (a physics perturbation only the rollout
and the row) and a rerun recomputes nothing. Each variant keeps its own episode report under
``runs/<variant>/``; the study's tables, plots and HTML page sit at the top of the folder.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from prefect import flow, get_run_logger

from collabot.config import load_study
from collabot.provenance import write_provenance
from collabot.report import write_episode_report
from collabot.report.html import write_html_report
from collabot.report.study import study_frame, write_study_report
from collabot.result import EpisodeResult
from collabot.study_options import StudyConfig
from flows.experiment import remove_stale_visuals, run_episodes
from flows.progress import Tracker, all_cached
from flows.runners import artifact_store, run_flow
from tasks.episode import load_result


@dataclass(frozen=True)
class StudyOutcome:
    """Every row's episode results (base first), the files written and the task-run states."""

    rows: list[tuple[str, list[EpisodeResult]]]
    frame: pd.DataFrame  # collabot.report.study.study_frame of the rows
    report_files: list[str]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


@flow(name="study", flow_run_name="study-{config.name}", log_prints=True)
def study_flow(config: StudyConfig) -> StudyOutcome:
    """Run the base and every variant on their episodes (at once on the runner), then report."""
    logger = get_run_logger()
    started = time.perf_counter()
    store = artifact_store(config.experiment.runner)
    runs = config.runs()
    keys = [(r, t, e) for r, (_, run) in enumerate(runs) for t, entry in enumerate(run.tasks)
            for e in range(entry.episodes)]
    trackers = [Tracker(f"{config.name} {name}", sum(t.episodes for t in run.tasks), "episodes")
                for name, run in runs]

    def finished(key: int, output: tuple[str, Counter[str]]) -> None:
        result = load_result(output[0])
        trackers[keys[key][0]].tick(all_cached(output[1]), f"{result.task} {result.episode}: "
                                    + ("success" if result.success else result.failure_category))

    outputs = run_episodes([(runs[r][1], t, e) for r, t, e in keys], store,
                           config.experiment.runner.kind == "sequential", finished)
    states: Counter[str] = Counter()
    rows: list[tuple[str, list[EpisodeResult]]] = [(name, []) for name, _ in runs]
    for (r, _, _), (path, episode_states) in zip(keys, outputs, strict=True):
        rows[r][1].append(load_result(path))
        states.update(episode_states)
    files: list[Path] = []
    for (name, run), (_, results) in zip(runs, rows, strict=True):
        remove_stale_visuals(run, results)
        files += write_episode_report(results, run.report_path, f"{config.name}: {name}", run.layout)
        files.append(write_html_report(run.report_path))
    numbers = study_frame(config, rows)
    files += write_study_report(config, rows, numbers, config.report_path)
    files.append(write_provenance(config.report_path, {"study": config},
                                  run={"seconds": round(time.perf_counter() - started, 1), "task_runs": dict(states)}))
    files.append(write_html_report(config.report_path))
    logger.info("study %s: task runs: %s", config.name, dict(states))
    return StudyOutcome(rows, numbers, [str(f) for f in files], dict(states))


def run_study(config: StudyConfig | str) -> StudyOutcome:
    """``study_flow`` on the task runner the base experiment names (a path is loaded first)."""
    if isinstance(config, str):
        config = load_study(Path(config))
    return run_flow(study_flow, config.experiment.runner, config)
