"""The training flow from the command line on a tiny dataset: dataset, both models, the eval report; a
rerun retrains nothing."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]


def test_training_flow_writes_the_eval_table_and_caches(tmp_path):
    dataset = yaml.safe_load((ROOT / "configs" / "datasets" / "small.yaml").read_text())
    dataset["objects"]["families"] = {"table_rect": {"count": 2}, "bench": {"count": 1}}
    dataset["output_dir"] = str(tmp_path / "data")
    (tmp_path / "dataset.yaml").write_text(yaml.safe_dump(dataset))
    training = {"kind": "training", "name": "tiny", "dataset": str(tmp_path / "dataset.yaml"), "epochs": 1,
                "batch_size": 8, "threads": 1, "model": {"point_dims": [32, 64, 128], "head_dims": [64]},
                "output_dir": str(tmp_path / "models"), "report_dir": str(tmp_path / "report")}
    config = tmp_path / "training.yaml"
    config.write_text(yaml.safe_dump(training))
    state = tmp_path / "state"
    env = {**os.environ, "COLLABOT_STATE": str(state), "PREFECT_HOME": str(state / "prefect"),
           "PREFECT_RESULTS_LOCAL_STORAGE_PATH": str(state / "results"), "COLLABOT_ARTIFACTS": str(state / "artifacts")}
    env.pop("PREFECT_API_URL", None)

    def run() -> str:
        done = subprocess.run([sys.executable, "-m", "flows.cli", "run", str(config)], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
        return done.stdout

    first = run()
    assert "LoGNet on the test split" in first
    with open(tmp_path / "report" / "eval.csv") as handle:
        methods = [row["method"] for row in csv.DictReader(handle)]
    assert methods == ["LoGNet (local crop)", "(a) whole view", "(b) analytic antipodal"]
    assert (tmp_path / "data_whole" / "manifest.json").is_file()
    checkpoint = tmp_path / "models" / "local" / "best.pt"
    stamp = checkpoint.stat().st_mtime_ns
    run()
    assert checkpoint.stat().st_mtime_ns == stamp  # cached: not retrained
