"""The Diffusion Policy baseline flow end to end on a tiny config: expert demonstrations, training,
closed-loop evaluation and the report; a rerun recomputes nothing. Real physics and planning throughout."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from cli_runner import ROOT, CliRunner

from collabot.config import load_run_config
from collabot.errors import ConfigError


def tiny_config(tmp_path: Path, **changes: str) -> Path:
    """The smoke experiment's lift of a small table (1 episode) as the expert, 1 demonstration, 2 epochs."""
    settings = {
        "demonstrations": "{demos_per_task: 1, max_attempts_per_task: 2}",
        "policy": "{down_dims: [16, 32], diffusion_step_embed_dim: 16, num_inference_steps: 4, sampler: ddim}",
        "training": "{epochs: 2, batch_size: 64, warmup_steps: 5, threads: 1}",
        **changes,
    }
    text = "\n".join([
        "kind: dp_baseline", "name: dp_tiny", f"experiment: {ROOT / 'configs/experiments/smoke.yaml'}",
        "experiment_overrides: [tasks.0.episodes=1]", *(f"{key}: {value}" for key, value in settings.items()),
        f"report_dir: {tmp_path / 'report'}"])
    path = tmp_path / "dp.yaml"
    path.write_text(text + "\n")
    return path


def test_a_bad_field_is_one_error_that_names_it(tmp_path):
    with pytest.raises(ConfigError, match="demos_per_task"):
        load_run_config(tiny_config(tmp_path, demonstrations="{demos_per_task: 0}"))
    config = load_run_config(tiny_config(tmp_path), ["training.epochs=3"])
    assert config.training.epochs == 3 and config.experiment.tasks[0].episodes == 1
    assert config.policy.down_dims == (16, 32) and config.policy.action_dim is None  # widths follow from the task
    with pytest.raises(ConfigError, match=r"policy\.pred_horizon: must be a multiple of 2"):
        load_run_config(tiny_config(tmp_path), ["policy.pred_horizon=9"])
    with pytest.raises(ConfigError, match=r"policy\.action_dim: unknown key"):
        load_run_config(tiny_config(tmp_path), ["policy.action_dim=20"])
    with pytest.raises(ConfigError, match="collabot_episodes"):
        load_run_config(tiny_config(tmp_path, collabot_episodes="no/such/episodes.csv"))
    # CollaBot's episodes, like the experiment, are found relative to the config file
    shipped = load_run_config(ROOT / "configs/baselines/dp_cpu.yaml")
    assert Path(shipped.collabot_episodes).is_file()


@pytest.mark.slow
def test_the_baseline_flow_demonstrates_trains_evaluates_and_caches(tmp_path: Path, run_cli: CliRunner) -> None:
    config = tiny_config(tmp_path)
    first = run_cli("run", config).stdout
    assert "Diffusion Policy (ours)" in first and "cached" not in first.split("task runs:")[-1]
    report = tmp_path / "report"
    with open(report / "attempts.csv") as handle:
        attempts = list(csv.DictReader(handle))
    kept = [a for a in attempts if a["success"] == "True"]
    assert len(kept) == 1 and Path(kept[0]["file"]).suffix == ".h5"  # attempts stop at the first success
    assert all(a["category"] for a in attempts if a["success"] == "False")
    with open(report / "episodes.csv") as handle:
        (episode,) = list(csv.DictReader(handle))
    assert episode["task"] == "table2" and int(episode["queries"]) >= 1
    with open(report / "training.csv") as handle:
        (budget,) = list(csv.DictReader(handle))
    assert budget["demonstrations"] == "1" and budget["epochs"] == "2" and int(budget["samples seen"]) > 0
    assert (report / "training_curves.png").stat().st_size > 0
    assert "Table III" in (report / "table3.md").read_text()

    second = run_cli("run", config).stdout
    assert "completed" not in second.split("task runs:")[-1].splitlines()[0]
