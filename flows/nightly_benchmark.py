"""``collabot run configs/nightly/default.yaml``: the nightly benchmark.

A fixed episode suite (an experiment, through ``run_experiment`` as a subflow) and a few
micro-benchmarks give a night's figures: each task's success rate, its mean stage times and the
micro-benchmarks' medians. They are compared with the previous night's (the newest earlier run
folder in the history), and figures worse beyond the thresholds are flagged as regressions.

The suite's times must be measured, not read back: every episode stage is a cached task, and a
second night with the same config would recompute nothing. So the subflow runs with its
``runner.result_storage`` set to a temporary folder, removed afterwards: its artifact store and
its Prefect results (where the cache records live) start empty, and the project's store and
cache are neither read nor touched. The suite's episode report (its rows and per-episode times)
stays in the run folder beside the figures; paths it names into the temporary store (numbered
images) are gone.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd
from prefect import flow, get_run_logger, task
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE

from collabot.benchmarking import MICRO_BENCHMARKS, Figure
from collabot.config import NightlyConfig, load_nightly
from collabot.provenance import code_version, write_provenance
from collabot.report.html import write_html_report
from collabot.report.nightly import (
    compare,
    comparison_markdown,
    episode_figures,
    figures_of,
    figures_record,
    new_run_folder,
    previous_run,
    write_nightly,
)
from flows.experiment import run_experiment


@dataclass(frozen=True)
class NightlyOutcome:
    """A night's figures, their comparison with the previous night, and what was written.

    ``regressions`` names the flagged figures; ``previous`` is the baseline's figures.json (None
    on the first night); ``experiment_states`` counts the suite's task runs (all ``Completed``).
    """

    run_dir: str
    figures: dict[str, Figure]
    comparison: pd.DataFrame
    regressions: list[str]
    previous: str | None
    report_files: list[str]
    experiment_states: dict[str, int]


@task(name="micro-benchmark", task_run_name="micro-{name}", cache_policy=NO_CACHE)
def micro_benchmark(name: str, repeats: int) -> Figure:
    """One micro-benchmark of ``collabot.benchmarking``, measured now (never cached)."""
    return MICRO_BENCHMARKS[name](repeats)


def suite_digest(config: NightlyConfig) -> str:
    """SHA-256 of what is measured (experiment, micro-benchmarks, repeats), not of the thresholds
    or folders: equal digests mean two nights ran the same suite."""
    suite = {"experiment": config.experiment.model_dump(mode="json"), "micro": config.micro,
             "repeats": config.repeats}
    return hashlib.sha256(json.dumps(suite, sort_keys=True).encode()).hexdigest()


def artifact_key(name: str) -> str:
    """A Prefect artifact key (lowercase letters, digits, dashes) for the suite, so the UI keeps
    one artifact per suite with every night as a version."""
    return "nightly-" + "".join(ch if ch.isalnum() else "-" for ch in name.lower()).strip("-")


@flow(name="nightly-benchmark", log_prints=True)
def nightly_benchmark(config: NightlyConfig | str) -> NightlyOutcome:
    """Measure the suite, compare with the previous night, write the run folder and flag regressions.

    ``config`` is a NightlyConfig or the path of its YAML (what a deployment passes).
    """
    logger = get_run_logger()
    if isinstance(config, str):
        config = load_nightly(Path(config))
    created = datetime.now(UTC)
    folder = new_run_folder(config.history_path, created)
    runner = config.experiment.runner
    # under the suite's own shared storage when it has one: remote workers must see the scratch store
    with tempfile.TemporaryDirectory(prefix="collabot-nightly-", dir=runner.storage_path) as scratch:
        experiment = config.experiment.model_copy(update={
            "report_dir": str(folder / "experiment"), "runner": runner.model_copy(update={"result_storage": scratch})})
        outcome = run_experiment(experiment)
    if outcome.task_states.get("Cached"):
        raise RuntimeError(f"the suite's episodes came from a cache ({outcome.task_states}): its times are not real")
    figures = episode_figures(outcome.results)
    for name in config.micro:
        figures[f"micro/{name}"] = micro_benchmark(name, config.repeats)

    record = figures_record(config.name, suite_digest(config), code_version(), created, figures)
    previous = previous_run(config.history_path, config.name, record["created"])
    table = compare(figures, figures_of(previous[1]) if previous else None, config.thresholds)
    markdown = comparison_markdown(table, record, previous)
    files = write_nightly(folder, config.report_path, record, table, markdown)
    files.append(write_provenance(folder, {"nightly": config}))
    files.append(write_html_report(folder))
    create_markdown_artifact(markdown=markdown, key=artifact_key(config.name),
                             description=f"nightly benchmark {config.name}: comparison with the previous night")

    regressions = table.loc[table["regression"], "name"].tolist()
    for row in table[table["regression"]].itertuples():
        logger.warning("regression: %s %.4g -> %.4g (change %+.3g, %s is better)", row.name, row.previous,
                       row.current, row.change, row.direction)
    logger.info("nightly %s: %d figures, %s", config.name, len(figures),
                f"{len(regressions)} regressions" if previous else "no previous run")
    return NightlyOutcome(str(folder), figures, table, regressions, str(previous[0]) if previous else None,
                          [str(f) for f in files] + outcome.report_files, outcome.task_states)
