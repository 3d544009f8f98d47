"""Config loading: unknown keys, bad values and missing files are one-line errors naming the field."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from collabot.config import ExperimentConfig, load_experiment
from collabot.errors import ConfigError
from collabot.options import apply_override, parse_override
from collabot.scene.options import TaskConfig

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "experiments" / "smoke.yaml"


def test_smoke_config_loads_with_its_task_file():
    config = load_experiment(SMOKE)
    assert isinstance(config, ExperimentConfig)
    assert config.tasks[0].task.name == "table2"
    assert config.tasks[0].episodes == 3


def test_override_sets_nested_and_list_values():
    config = load_experiment(SMOKE, ["tasks.0.episodes=1", "stages.selection.selector=random", "seed=7"])
    assert config.tasks[0].episodes == 1
    assert config.stages.selection.selector == "random"
    assert config.seed == 7


@pytest.mark.parametrize(
    ("override", "field", "message"),
    [
        ("stages.sim.bogus=1", "stages.sim.bogus", "unknown key"),
        ("tasks.0.task.num_robots=-1", "tasks.0.task.num_robots", "greater than or equal to 1"),
        ("tasks.0.episodes=0", "tasks.0.episodes", "greater than or equal to 1"),
        ("stages.selection.selector=oracle", "stages.selection.selector", "geometric"),
    ],
)
def test_bad_values_name_file_and_field(override, field, message):
    with pytest.raises(ConfigError) as error:
        load_experiment(SMOKE, [override])
    assert error.value.field == field
    assert str(SMOKE) in str(error.value) and message in str(error.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="file not found") as error:
        load_experiment(tmp_path / "nope.yaml")
    assert error.value.file == str(tmp_path / "nope.yaml")


def test_task_file_errors_name_the_task_file(tmp_path):
    (tmp_path / "task.yaml").write_text("name: t\ninstruction: x\nnum_robots: 2\nwheels: 4\n")
    (tmp_path / "exp.yaml").write_text("name: e\ntasks:\n  - task: task.yaml\n")
    with pytest.raises(ConfigError) as error:
        load_experiment(tmp_path / "exp.yaml")
    assert error.value.file == str(tmp_path / "task.yaml") and error.value.field == "wheels"


def test_fewer_candidates_than_robots_is_rejected():
    with pytest.raises(ValueError, match="num_candidates"):
        TaskConfig(name="t", instruction="x", num_robots=3, num_candidates=2)


def test_override_syntax_and_list_bounds():
    with pytest.raises(ConfigError, match=r"path\.to\.key=value"):
        parse_override("no-equals-sign")
    data = {"tasks": [{"episodes": 1}]}
    apply_override(data, ["tasks", "0", "episodes"], 5)
    assert data["tasks"][0]["episodes"] == 5
    with pytest.raises(ConfigError, match="out of range"):
        apply_override(data, ["tasks", "3", "episodes"], 5)


@pytest.mark.parametrize(
    "args",
    [
        ["run", str(SMOKE), "--set", "stages.sim.bogus=1"],
        ["run", str(SMOKE), "--set", "tasks.0.task.num_robots=-1"],
        ["run", "configs/experiments/missing.yaml"],
    ],
)
def test_cli_config_errors_exit_2_with_one_line_and_touch_no_report(tmp_path, args):
    report_dir = tmp_path / "reports"
    command = [sys.executable, "-m", "flows.cli", *args]
    if "missing" not in args[1]:
        command += ["--set", f"report_dir={report_dir}"]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={"COLLABOT_STATE": str(tmp_path / "state"), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.startswith("collabot:")]
    assert len(lines) == 1, done.stderr
    assert not report_dir.exists() and not (tmp_path / "state").exists()
