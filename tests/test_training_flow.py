"""The training flow from the command line on a tiny dataset: dataset, both models, the eval report; a
rerun retrains nothing."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml
from cli_runner import ROOT, CliRunner

pytestmark = pytest.mark.slow


def test_training_flow_writes_the_eval_table_and_caches(tmp_path: Path, run_cli: CliRunner) -> None:
    dataset = yaml.safe_load((ROOT / "configs" / "datasets" / "small.yaml").read_text())
    dataset["objects"]["families"] = {"table_rect": {"count": 2}, "bench": {"count": 1}}
    dataset["output_dir"] = str(tmp_path / "data")
    (tmp_path / "dataset.yaml").write_text(yaml.safe_dump(dataset))
    training = {"kind": "training", "name": "tiny", "dataset": str(tmp_path / "dataset.yaml"), "epochs": 1,
                "batch_size": 8, "threads": 1, "model": {"point_dims": [32, 64, 128], "head_dims": [64]},
                "output_dir": str(tmp_path / "models"), "report_dir": str(tmp_path / "report")}
    config = tmp_path / "training.yaml"
    config.write_text(yaml.safe_dump(training))

    first = run_cli("run", config).stdout
    assert "LoGNet on the test split" in first
    with open(tmp_path / "report" / "eval.csv") as handle:
        methods = [row["method"] for row in csv.DictReader(handle)]
    assert methods == ["LoGNet (local crop)", "LoGNet + closing step", "(a) whole view", "(b) analytic antipodal"]
    assert (tmp_path / "data_whole" / "manifest.json").is_file()
    checkpoint = tmp_path / "models" / "local" / "best.pt"
    stamp = checkpoint.stat().st_mtime_ns
    run_cli("run", config)
    assert checkpoint.stat().st_mtime_ns == stamp  # cached: not retrained
