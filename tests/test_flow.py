"""The smoke flow under a temporary Prefect home: it runs, reports, and a rerun recomputes nothing."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]


def collabot_run(tmp_path: Path, *overrides: str) -> str:
    state = tmp_path / "state"
    env = {
        **os.environ,
        "COLLABOT_STATE": str(state),
        "PREFECT_HOME": str(state / "prefect"),
        "PREFECT_RESULTS_LOCAL_STORAGE_PATH": str(state / "results"),
        "COLLABOT_ARTIFACTS": str(state / "artifacts"),
    }
    env.pop("PREFECT_API_URL", None)
    command = [sys.executable, "-m", "flows.cli", "run", "configs/experiments/smoke.yaml",
               "--set", "tasks.0.episodes=1", "--set", f"report_dir={tmp_path / 'report'}", *overrides]
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done.stdout


def test_smoke_flow_reports_and_caches(tmp_path):
    first = collabot_run(tmp_path)
    assert "task runs: 8 completed" in first
    with open(tmp_path / "report" / "episodes.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 1 and rows[0]["task"] == "table2"
    assert {"success", "failure_category", "time_rollout_s", "max_slip_m"} <= set(rows[0])
    assert "table2" in (tmp_path / "report" / "success.md").read_text()
    assert json.loads((tmp_path / "report" / "provenance.json").read_text())["configs"]["experiment"]
    numbered = Path(rows[0]["numbered_image"])  # the K labels drawn on view s_i, their pixels beside it
    assert numbered.is_file() and numbered.suffix == ".png"
    labels = json.loads(numbered.with_suffix(".json").read_text())
    assert len(labels) == int(rows[0]["num_candidates"])

    second = collabot_run(tmp_path)
    assert "task runs: 8 cached" in second
    assert "nothing recomputed" in second

    # a success tolerance only changes the judgement: every stage before it stays cached
    third = collabot_run(tmp_path, "--set", "stages.success.slip_limit_m=0.05")
    assert "1 completed" in third and "7 cached" in third
