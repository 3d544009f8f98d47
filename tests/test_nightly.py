"""The nightly benchmark: regression flags of the comparison, the night's figures, the baseline it is
compared with, the suite's digest, the config, and the flow run twice with a doctored baseline."""

from __future__ import annotations

import csv
import json
import math
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import get_args

import pytest
import yaml
from cli_runner import ROOT, CliRunner

from collabot.benchmarking import MICRO_BENCHMARKS, Figure
from collabot.config import MicroBenchmark, NightlyThresholds, load_run_config
from collabot.errors import ConfigError
from collabot.report.nightly import (
    compare,
    comparison_markdown,
    episode_figures,
    figures_of,
    figures_record,
    new_run_folder,
    previous_run,
)
from collabot.result import EpisodeResult

MIDNIGHT = datetime(2026, 3, 1, 2, 0, 0, tzinfo=UTC)


def _flags(table) -> dict[str, bool]:
    return dict(zip(table["name"], table["regression"], strict=True))


def test_compare_flags_drops_and_slowdowns_beyond_the_thresholds_only():
    previous = {"success_rate/a": Figure(1.0, "success"), "success_rate/b": Figure(0.8, "success"),
                "time/a/rollout": Figure(10.0, "seconds"), "time/a/ik": Figure(1.0, "seconds"),
                "time/a/scene": Figure(0.001, "seconds"), "time/a/stage1": Figure(2.0, "seconds"),
                "micro/rollout": Figure(5.0, "speed"), "micro/fast": Figure(5.0, "speed")}
    current = {"success_rate/a": Figure(2 / 3, "success"),  # one of three episodes more failed
               "success_rate/b": Figure(0.7, "success"),  # a drop of exactly the threshold
               "time/a/rollout": Figure(13.0, "seconds"),  # +30 %
               "time/a/ik": Figure(1.2, "seconds"),  # +20 %
               "time/a/scene": Figure(0.01, "seconds"),  # ×10, but by 9 ms
               "time/a/stage1": Figure(1.0, "seconds"),  # faster: lower is better
               "micro/rollout": Figure(3.9, "speed"),  # 5× → 3.9× real time: 28 % more time
               "micro/fast": Figure(9.0, "speed")}  # faster: higher is better
    table = compare(current, previous, NightlyThresholds())
    assert _flags(table) == {"success_rate/a": True, "success_rate/b": False, "time/a/rollout": True,
                             "time/a/ik": False, "time/a/scene": False, "time/a/stage1": False,
                             "micro/rollout": True, "micro/fast": False}
    rows = table.set_index("name")
    assert rows.loc["success_rate/a", "change"] == pytest.approx(-1 / 3)  # absolute for success rates
    assert rows.loc["time/a/rollout", "change"] == pytest.approx(0.3)  # relative for times
    assert rows.loc["micro/rollout", "direction"] == "higher" and rows.loc["time/a/ik", "direction"] == "lower"


def _rate(successes: int, episodes: int, first: bool = True) -> Figure:
    """A success rate over ``episodes`` with its outcomes: the first (or last) ``successes`` succeed."""
    outcomes = [k < successes for k in range(episodes)]
    return Figure(successes / episodes, "success", tuple(outcomes if first else outcomes[::-1]))


def test_a_success_drop_must_be_outside_the_noise_and_the_test_is_named():
    previous = {"success_rate/small": _rate(9, 10), "success_rate/large": _rate(45, 50),
                "success_rate/shuffled": _rate(8, 10), "success_rate/old": Figure(0.9, "success")}
    current = {"success_rate/small": _rate(7, 10),  # -20 points, but only 2 episodes lost: p = 0.5
               "success_rate/large": _rate(30, 50),  # 15 lost: p = 2 · 0.5^15
               "success_rate/shuffled": _rate(6, 10, first=False),  # 4 lost, 2 gained: p = 0.6875
               "success_rate/old": _rate(2, 10)}  # the baseline has no episodes: tonight's interval decides
    table = compare(current, previous, NightlyThresholds()).set_index("name")
    assert table["regression"].to_dict() == {"success_rate/small": False, "success_rate/large": True,
                                             "success_rate/shuffled": False, "success_rate/old": True}
    assert table.loc["success_rate/large", "test"] == f"exact McNemar p={2 * 0.5 ** 15:.3g} (15 lost, 0 gained)"
    assert table.loc["success_rate/small", "test"] == "exact McNemar p=0.5 (2 lost, 0 gained)"
    assert table.loc["success_rate/shuffled", "test"] == "exact McNemar p=0.688 (4 lost, 2 gained)"
    assert table.loc["success_rate/old", "test"] == "Wilson 95 % interval [6, 51] %"
    assert table.loc["success_rate/large", "interval"] == "[46, 72] %"


def test_figures_keep_their_outcomes_through_the_record():
    figures = {"success_rate/tbl": _rate(2, 3), "time/tbl/rollout": Figure(1.0, "seconds")}
    record = json.loads(json.dumps(figures_record("n", "suite", "code", MIDNIGHT, figures)))
    assert figures_of(record) == figures
    assert "outcomes" not in record["figures"]["time/tbl/rollout"]


def test_compare_without_a_previous_run_or_with_figures_on_one_side_only_flags_nothing():
    current = {"time/a/rollout": Figure(13.0, "seconds"), "micro/new": Figure(1.0, "seconds")}
    first = compare(current, None, NightlyThresholds())
    assert not first["regression"].any() and first["previous"].isna().all()
    table = compare(current, {"time/a/rollout": Figure(1.0, "seconds"), "micro/gone": Figure(1.0, "seconds")},
                    NightlyThresholds())
    assert _flags(table) == {"time/a/rollout": True, "micro/new": False, "micro/gone": False}
    assert math.isnan(table.set_index("name").loc["micro/gone", "current"])


def test_every_configurable_micro_benchmark_exists():
    assert set(MICRO_BENCHMARKS) == set(get_args(MicroBenchmark))


def test_nightly_config_inlines_and_shrinks_its_experiment(tmp_path):
    config = load_run_config(ROOT / "configs/nightly/default.yaml", ["experiment.tasks.0.episodes=1"])
    assert config.kind == "nightly" and config.experiment.tasks[0].task.name == "table2"
    assert config.experiment.tasks[0].episodes == 1 and config.report_path == config.history_path
    bad = tmp_path / "bad.yaml"
    smoke = str(ROOT / "configs/experiments/smoke.yaml")
    bad.write_text(yaml.safe_dump({"kind": "nightly", "name": "x", "experiment": smoke,
                                   "experiment_overrides": ["stages.perception.source=laser"]}))
    with pytest.raises(ConfigError, match=r"smoke\.yaml.*stages\.perception\.source"):
        load_run_config(bad)


def _episode(task: str, success: bool, timings: dict[str, float], sim_time_s: float = math.nan) -> EpisodeResult:
    return EpisodeResult(task=task, episode=0, seed=0, success=success,
                         failure_category="" if success else "ik_infeasible", failure_reason="", object_id="o",
                         object_mass_kg=8.0, num_robots=2, perception_source="mesh", selector="geometric",
                         timings=timings, sim_time_s=sim_time_s)


def test_episode_figures_average_each_stage_over_the_episodes_that_ran_it() -> None:
    results = [_episode("tbl", True, {"scene": 1.0, "perception": 2.0, "capture": 1.5, "rollout": 10.0}, 40.0),
               _episode("tbl", False, {"scene": 3.0, "perception": 4.0, "rollout": math.nan}),  # failed before it
               _episode("chr", False, {"scene": 0.5})]
    figures = episode_figures(results)
    assert figures == {"success_rate/tbl": Figure(0.5, "success", (True, False)),
                       "time/tbl/scene": Figure(2.0, "seconds"), "time/tbl/perception": Figure(3.0, "seconds"),
                       "time/tbl/capture": Figure(1.5, "seconds"), "time/tbl/rollout": Figure(10.0, "seconds"),
                       # the rolled-out episode only, its capture inside perception counted once
                       "time/tbl/non_rollout": Figure(3.0, "seconds"), "speed/tbl/rollout": Figure(4.0, "speed"),
                       "success_rate/chr": Figure(0.0, "success", (False,)), "time/chr/scene": Figure(0.5, "seconds")}
    assert list(figures)[:5] == ["success_rate/tbl", "time/tbl/scene", "time/tbl/perception", "time/tbl/capture",
                                 "time/tbl/rollout"]


def _night(history: Path, name: str, created: datetime, rollout_s: float) -> Path:
    """A run folder of suite ``name`` created at ``created`` whose figures.json holds one rollout time."""
    folder = new_run_folder(history, created)
    record = figures_record(name, "suite", "code", created, {"time/tbl/rollout": Figure(rollout_s, "seconds")})
    (folder / "figures.json").write_text(json.dumps(record))
    return folder


def test_the_baseline_is_the_newest_earlier_run_of_the_same_suite(tmp_path: Path) -> None:
    history = tmp_path / "history"
    first = _night(history, "default", MIDNIGHT, 1.0)
    second = _night(history, "default", MIDNIGHT + timedelta(days=1), 2.0)
    _night(history, "other", MIDNIGHT + timedelta(days=1, hours=12), 3.0)  # another suite in the same history
    _night(history, "default", MIDNIGHT + timedelta(days=3), 4.0)  # later than the night asking
    asking = figures_record("default", "suite", "code", MIDNIGHT + timedelta(days=2), {})["created"]
    path, record = previous_run(history, "default", asking)
    assert path == second / "figures.json"
    assert figures_of(record) == {"time/tbl/rollout": Figure(2.0, "seconds")}
    first_created = figures_record("default", "suite", "code", MIDNIGHT, {})["created"]
    assert previous_run(history, "default", first_created) is None  # nothing before the first night
    assert previous_run(history, "nobody", asking) is None
    assert first.name == "2026-03-01T020000Z"
    # two runs in the same second get folders of their own
    assert new_run_folder(history, MIDNIGHT).name == "2026-03-01T020000Z-2"
    assert new_run_folder(history, MIDNIGHT).name == "2026-03-01T020000Z-3"


def test_the_comparison_names_its_regressions_its_baseline_and_a_changed_suite(tmp_path: Path) -> None:
    current = {"time/tbl/rollout": Figure(13.0, "seconds"), "success_rate/tbl": Figure(1.0, "success")}
    old = figures_record("default", "old-suite", "c0ffee", MIDNIGHT, {"time/tbl/rollout": Figure(10.0, "seconds"),
                                                                     "success_rate/tbl": Figure(1.0, "success")})
    record = figures_record("default", "new-suite", "beef42", MIDNIGHT + timedelta(days=1), current)
    table = compare(current, figures_of(old), NightlyThresholds())
    baseline = tmp_path / "2026-03-01T020000Z" / "figures.json"
    text = comparison_markdown(table, record, (baseline, old))
    assert text.startswith(f"# Nightly benchmark default: {record['created']} (code beef42)\n")
    assert "Regressions: time/tbl/rollout. Compared with the previous run 2026-03-01T020000Z (code c0ffee)." in text
    assert "The suite changed since then" in text
    same_suite = comparison_markdown(table, {**record, "suite": "old-suite"}, (baseline, old))
    assert "The suite changed" not in same_suite
    first = comparison_markdown(compare(current, None, NightlyThresholds()), record, None)
    assert "No regressions. No previous run: these figures are the baseline of the next night." in first


def test_the_suite_digest_follows_what_is_measured_not_the_thresholds_or_folders(tmp_path: Path) -> None:
    from flows.nightly_benchmark import artifact_key, suite_digest

    config = load_run_config(ROOT / "configs/nightly/default.yaml")
    digest = suite_digest(config)
    elsewhere = config.model_copy(update={"thresholds": NightlyThresholds(time_increase=2.0),
                                          "history_dir": str(tmp_path / "history"), "report_dir": str(tmp_path)})
    assert suite_digest(elsewhere) == digest
    other_suites = [config.model_copy(update={"repeats": config.repeats + 1}),
                    config.model_copy(update={"micro": config.micro[:1]}),
                    load_run_config(ROOT / "configs/nightly/default.yaml", ["experiment.tasks.0.episodes=1"])]
    assert all(suite_digest(other) != digest for other in other_suites)
    assert artifact_key(config.name) == "nightly-default"
    assert artifact_key("GPU Night_2 ") == "nightly-gpu-night-2"  # Prefect's keys: lowercase, digits, dashes


@pytest.mark.slow
def test_nightly_run_twice_flags_a_regression_injected_into_the_baseline(tmp_path: Path, run_cli: CliRunner) -> None:
    history = tmp_path / "history"
    config = tmp_path / "nightly.yaml"
    config.write_text(yaml.safe_dump({
        "kind": "nightly", "name": "test", "experiment": str(ROOT / "configs/experiments/smoke.yaml"),
        "experiment_overrides": ["tasks.0.episodes=1", "stages.perception.source=mesh"],
        "micro": ["grasp_metrics", "toppra"], "repeats": 3,
        # generous: timing noise between two runs on a busy machine stays far below 3×
        "thresholds": {"time_increase": 2.0}, "history_dir": str(history)}))

    first = run_cli("run", config)
    assert "No previous run" in first.stdout
    (baseline,) = history.glob("*/figures.json")
    record = json.loads(baseline.read_text())
    expected = {"success_rate/table2", "time/table2/rollout", "micro/grasp_metrics", "micro/toppra"}
    assert expected <= set(record["figures"])
    # the injected regression: the baseline's episode stages were ten times faster than measured
    for name, figure in record["figures"].items():
        if name.startswith("time/"):
            figure["value"] /= 10
    baseline.write_text(json.dumps(record))

    second = run_cli("run", config, check=False)
    assert second.returncode == 1, second.stdout[-3000:] + second.stderr[-3000:]  # 1: regressions found
    latest = json.loads((history / "latest.json").read_text())
    run_dir = Path(latest["run_dir"])
    assert run_dir != baseline.parent and f"previous run {baseline.parent.name}" in second.stdout
    assert "Regressions: " in second.stdout
    with open(run_dir / "comparison.csv") as handle:
        flags = {row["name"]: row["regression"] == "True" for row in csv.DictReader(handle)}
    assert flags["time/table2/rollout"]  # 15 s against a doctored 1.5 s
    # undoctored figures stay within the generous threshold: the same seeded episode succeeds
    # (or fails) again and the micro-benchmarks measure alike
    assert not flags["success_rate/table2"] and not flags["micro/grasp_metrics"] and not flags["micro/toppra"]
    # the suite ran in a scratch store: the project's artifact store was never written
    assert not (tmp_path / "state" / "artifacts").exists()
    assert (run_dir / "experiment" / "episodes.csv").is_file() and (run_dir / "provenance.json").is_file()

