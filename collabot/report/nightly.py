"""The nightly benchmark's figures, their comparison with the previous night, and its files.

A run folder ``<history_dir>/<timestamp>/`` holds ``figures.json`` (every figure with its kind,
the suite's digest, the code version), ``comparison.md`` and ``comparison.csv``. The previous run
is the newest earlier ``figures.json`` of the same suite name in the history folder, so the
history is the baseline: nothing else has to be kept or configured. ``latest.json`` (a copy of
the newest figures with the path of its run folder) and the latest ``comparison.md`` sit in the
report folder for people and scripts that want last night's state without a directory scan.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from collabot.artifacts import atomic_write_text
from collabot.benchmarking import Figure
from collabot.config import NightlyThresholds
from collabot.report.markdown import write_csv
from collabot.report.statistics import paired_comparison, wilson_interval
from collabot.result import PERCEPTION_PARTS, STAGES, EpisodeResult

COLUMNS = ["name", "previous", "current", "change", "direction", "interval", "regression", "test"]


def episode_figures(results: Sequence[EpisodeResult]) -> dict[str, Figure]:
    """Per task: ``success_rate/<task>`` and ``time/<task>/<stage>``, the mean wall time of each
    stage over the episodes that ran it (a failed episode has no times for its later stages).

    Over the episodes that reached their rollout, also ``time/<task>/non_rollout`` (every stage
    but the rollout, the perception parts counted once) and ``speed/<task>/rollout``: the
    rollout's real-time factor inside the episode (simulated per wall-clock second).
    """
    figures: dict[str, Figure] = {}
    for task in dict.fromkeys(r.task for r in results):
        episodes = [r for r in results if r.task == task]
        figures[f"success_rate/{task}"] = Figure(float(np.mean([r.success for r in episodes])), "success",
                                                 tuple(bool(r.success) for r in episodes))
        for stage in STAGES:
            times = [r.timings[stage] for r in episodes if math.isfinite(r.timings.get(stage, math.nan))]
            if times:
                figures[f"time/{task}/{stage}"] = Figure(float(np.mean(times)), "seconds")
        rolled = [r for r in episodes if r.timings.get("rollout", 0.0) > 0 and math.isfinite(r.sim_time_s)]
        if rolled:
            figures[f"time/{task}/non_rollout"] = Figure(float(np.mean([
                sum(s for stage, s in r.timings.items() if stage != "rollout" and stage not in PERCEPTION_PARTS)
                for r in rolled])), "seconds")
            figures[f"speed/{task}/rollout"] = Figure(float(np.mean([r.sim_time_s / r.timings["rollout"]
                                                                     for r in rolled])), "speed")
    return figures


def is_regression(kind: str, previous: float, current: float, thresholds: NightlyThresholds) -> bool:
    """Whether ``current`` is worse than ``previous`` beyond the thresholds (see
    ``collabot.config.NightlyThresholds``); a figure missing on either side is no regression. For a
    success rate this is the threshold alone; ``success_regression`` adds the test of its noise."""
    if not (math.isfinite(previous) and math.isfinite(current)):
        return False
    if kind == "success":  # rounded: 0.8 - 0.7 must not count as more than a 0.1 drop
        return round(previous - current, 9) > thresholds.success_drop
    if kind == "seconds":
        return (current > previous * (1 + thresholds.time_increase)
                and current - previous > thresholds.min_time_increase_s)
    return previous > current * (1 + thresholds.time_increase)  # speed: the time it stands for grew


def success_regression(previous: Figure, current: Figure, thresholds: NightlyThresholds) -> tuple[bool, str]:
    """Whether a success rate regressed, and the test that decided.

    The drop must pass ``success_drop`` and be outside the noise: with both nights' episode outcomes
    of the same suite (paired), the exact McNemar test (p < ``significance``); with only tonight's,
    the previous rate above tonight's Wilson interval; with neither, the threshold alone decides.
    """
    beyond = is_regression("success", previous.value, current.value, thresholds)
    if previous.outcomes and len(previous.outcomes) == len(current.outcomes):
        paired = paired_comparison(dict(enumerate(previous.outcomes)), dict(enumerate(current.outcomes)))
        return beyond and paired.p_value < thresholds.significance, \
            f"exact McNemar p={paired.p_value:.3g} ({paired.only_base} lost, {paired.only_variant} gained)"
    if current.outcomes:
        rate = wilson_interval(sum(current.outcomes), len(current.outcomes), 1 - thresholds.significance)
        return beyond and previous.value > rate.high, \
            f"Wilson {100 * (1 - thresholds.significance):.0f} % interval {rate.bracket()} %"
    return beyond, "threshold only (no episode outcomes)"


def compare(current: dict[str, Figure], previous: dict[str, Figure] | None,
            thresholds: NightlyThresholds) -> pd.DataFrame:
    """One row per figure of either run: both values, the change, which way is better, and
    whether it regressed.

    ``change`` is the absolute difference for success rates (the threshold is absolute too) and
    the relative change (current / previous − 1) for times and speeds. Without a previous run
    every ``previous`` is NaN and nothing is a regression.
    """
    previous = previous or {}
    rows = []
    for name in [*current, *(n for n in previous if n not in current)]:
        figure = current.get(name) or previous[name]
        old = previous[name].value if name in previous else math.nan
        new = current[name].value if name in current else math.nan
        change = new - old if figure.kind == "success" else (new / old - 1 if old else math.nan)
        regression, test = is_regression(figure.kind, old, new, thresholds), ""
        if figure.kind == "success" and name in previous and name in current:
            regression, test = success_regression(previous[name], current[name], thresholds)
        outcomes = current[name].outcomes if name in current else ()
        interval = wilson_interval(sum(outcomes), len(outcomes)).bracket() + " %" if outcomes else ""
        rows.append({"name": name, "previous": old, "current": new, "change": change,
                     "direction": figure.direction, "interval": interval, "regression": regression, "test": test})
    return pd.DataFrame(rows, columns=COLUMNS)


def new_run_folder(history: Path, now: datetime) -> Path:
    """A fresh ``<history>/<UTC timestamp>`` folder (``-2``, ``-3``, ... if that second is taken)."""
    stamp = now.astimezone(UTC).strftime("%Y-%m-%dT%H%M%SZ")
    for attempt in range(1, 1000):
        folder = history / (stamp if attempt == 1 else f"{stamp}-{attempt}")
        try:
            folder.mkdir(parents=True)
            return folder
        except FileExistsError:
            continue
    raise FileExistsError(f"{history}: no free run folder for {stamp}")


def figures_record(name: str, suite: str, code_version: str, created: datetime,
                   figures: dict[str, Figure]) -> dict:
    """The JSON of ``figures.json``: what was measured, for which suite and code, and when."""
    return {"name": name, "suite": suite, "code_version": code_version,
            "created": created.astimezone(UTC).isoformat(timespec="microseconds"),
            "figures": {key: {"value": f.value, "kind": f.kind,
                              **({"outcomes": list(f.outcomes)} if f.outcomes else {})}
                        for key, f in figures.items()}}


def figures_of(record: dict) -> dict[str, Figure]:
    """The figures of a ``figures.json`` record."""
    return {key: Figure(float(f["value"]), f["kind"], tuple(bool(o) for o in f.get("outcomes", ())))
            for key, f in record["figures"].items()}


def previous_run(history: Path, name: str, before: str) -> tuple[Path, dict] | None:
    """The newest ``figures.json`` under ``history`` of the suite ``name`` created before ``before``
    (an ISO time), with its path; None if there is none."""
    earlier = []
    for path in history.glob("*/figures.json"):
        record = json.loads(path.read_text())
        if record.get("name") == name and record["created"] < before:
            earlier.append((record["created"], path, record))
    if not earlier:
        return None
    _, path, record = max(earlier, key=lambda item: item[0])
    return path, record


def comparison_markdown(table: pd.DataFrame, record: dict, previous: tuple[Path, dict] | None) -> str:
    """The comparison table with a heading and a footer naming the baseline (or its absence)."""
    heading = f"Nightly benchmark {record['name']}: {record['created']} (code {record['code_version']})"
    if previous is None:
        baseline = "No previous run: these figures are the baseline of the next night."
    else:
        path, old = previous
        baseline = f"Compared with the previous run {path.parent.name} (code {old['code_version']})."
        if old.get("suite") != record["suite"]:
            baseline += " The suite changed since then (another experiment, benchmarks or repeats)."
    regressions = table.loc[table["regression"], "name"].tolist()
    verdict = f"Regressions: {', '.join(regressions)}." if regressions else "No regressions."
    footer = (f"{verdict} {baseline}\n\nchange: the absolute difference for success rates, the relative "
              "change (current / previous − 1) for times [s] and speeds (real-time factor); direction: which "
              "way is better; interval: tonight's success rate's 95 % Wilson interval. A success rate "
              "regresses only when it dropped by more than the threshold and the drop is outside the noise; "
              "test: what decided (the exact McNemar test on the two nights' episodes, or the interval).")
    body = table.to_markdown(index=False, floatfmt=".4g")
    return f"# {heading}\n\n{body}\n\n{footer}\n"


def write_nightly(folder: Path, report: Path, record: dict, table: pd.DataFrame, markdown: str) -> list[Path]:
    """``figures.json`` and ``comparison.{md,csv}`` in the run folder, then ``latest.json`` and the
    latest ``comparison.md`` in the report folder (last, so they only ever name a complete run)."""
    files = [atomic_write_text(folder / "figures.json", json.dumps(record, indent=1)),
             atomic_write_text(folder / "comparison.md", markdown), write_csv(folder / "comparison.csv", table)]
    latest = {**record, "run_dir": str(folder)}
    files.append(atomic_write_text(report / "comparison.md", markdown))
    files.append(atomic_write_text(report / "latest.json", json.dumps(latest, indent=1)))
    return files
