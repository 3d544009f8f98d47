"""The nightly benchmark: regression flags of the comparison, the config, and the flow run twice
with a doctored baseline."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import get_args

import pytest
import yaml

from collabot.benchmarking import MICRO_BENCHMARKS, Figure
from collabot.config import MicroBenchmark, NightlyThresholds, load_run_config
from collabot.errors import ConfigError
from collabot.report.nightly import compare

ROOT = Path(__file__).resolve().parents[1]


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


def test_the_flow_takes_the_config_path_a_deployment_passes():
    from flows.nightly_benchmark import nightly_benchmark

    path = "configs/nightly/default.yaml"
    assert nightly_benchmark.validate_parameters({"config": path}) == {"config": path}


def _run(tmp_path: Path, config: Path) -> subprocess.CompletedProcess:
    state = tmp_path / "state"
    env = {**os.environ, "COLLABOT_STATE": str(state), "PREFECT_HOME": str(state / "prefect"),
           "PREFECT_RESULTS_LOCAL_STORAGE_PATH": str(state / "results"), "COLLABOT_ARTIFACTS": str(state / "artifacts")}
    env.pop("PREFECT_API_URL", None)
    return subprocess.run([sys.executable, "-m", "flows.cli", "run", str(config)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)


@pytest.mark.slow
def test_nightly_run_twice_flags_a_regression_injected_into_the_baseline(tmp_path):
    history = tmp_path / "history"
    config = tmp_path / "nightly.yaml"
    config.write_text(yaml.safe_dump({
        "kind": "nightly", "name": "test", "experiment": str(ROOT / "configs/experiments/smoke.yaml"),
        "experiment_overrides": ["tasks.0.episodes=1", "stages.perception.source=mesh"],
        "micro": ["grasp_metrics", "toppra"], "repeats": 3,
        # generous: timing noise between two runs on a busy machine stays far below 3×
        "thresholds": {"time_increase": 2.0}, "history_dir": str(history)}))

    first = _run(tmp_path, config)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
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

    second = _run(tmp_path, config)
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

