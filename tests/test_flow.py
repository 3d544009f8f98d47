"""The smoke flow under a temporary Prefect home: it runs, reports, and a rerun recomputes nothing."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from cli_runner import CliRunner

from collabot.grasping.numbered_image import NumberedCandidates
from collabot.store import load

pytestmark = pytest.mark.slow


def smoke_run(run_cli: CliRunner, *overrides: str) -> str:
    """The smoke experiment's first episode, reported in ``<tmp_path>/report``: what it printed."""
    return run_cli("run", "configs/experiments/smoke.yaml", "--set", "tasks.0.episodes=1",
                   "--set", f"report_dir={run_cli.tmp_path / 'report'}", *overrides).stdout


def test_smoke_flow_reports_and_caches(tmp_path: Path, run_cli: CliRunner) -> None:
    first = smoke_run(run_cli)
    assert "task runs: 9 completed" in first
    with open(tmp_path / "report" / "episodes.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 1 and rows[0]["task"] == "table2"
    assert {"success", "failure_category", "time_rollout_s", "max_slip_m"} <= set(rows[0])
    assert "table2" in (tmp_path / "report" / "success.md").read_text()
    assert json.loads((tmp_path / "report" / "provenance.json").read_text())["configs"]["experiment"]
    numbered = Path(rows[0]["numbered_image"])  # the K labels drawn on view s_i, a declared stage output
    assert numbered.is_file() and numbered.suffix == ".png"
    stored = [load(path, NumberedCandidates | None).value for path in numbered.parent.glob("*.json")]
    (labels,) = [image.pixels for image in stored if image is not None and image.png_file == str(numbered)]
    assert len(labels) == int(rows[0]["num_candidates"])

    stale = tmp_path / "report" / "episodes" / "table2-5.png"  # an earlier run's failure sheet
    stale.parent.mkdir(exist_ok=True)
    stale.write_bytes(b"\x89PNG")
    second = smoke_run(run_cli)
    assert "task runs: 9 cached" in second
    assert not stale.exists()  # no episode of this run asked for it: the page would show it
    assert "nothing recomputed" in second
    assert "1 of 1 episodes read from their memo" in run_log(second)  # no stage task was even asked

    # a success tolerance only changes the judgement: every stage before it stays cached
    third = smoke_run(run_cli, "--set", "stages.success.slip_limit_m=0.05")
    assert "1 completed" in third and "8 cached" in third

    # the in-process runner walks the same stage table: the replayed episode is the stored row
    replay = json.loads(run_cli("episode", "table2", "--experiment", "configs/experiments/smoke.yaml",
                                "--episode", "0", "--json").stdout)
    assert_same_row(rows[0], replay)

    # an edited result and a deleted rollout are not trusted: they are computed again, the rest is cached
    artifacts = run_cli.state() / "artifacts"
    for path in (artifacts / "result").glob("*.json"):
        record = json.loads(path.read_text())
        record["value"].update(success=not record["value"]["success"], failure_reason="TAMPERED")
        path.write_text(json.dumps(record))
    for path in (artifacts / "rollout").glob("*.json"):
        path.unlink()
    repaired = smoke_run(run_cli)
    assert "task runs: 7 cached, 2 completed" in repaired, repaired
    assert "from their memo" not in run_log(repaired)  # the memo names a damaged artifact: not trusted
    with open(tmp_path / "report" / "episodes.csv") as handle:
        (row,) = list(csv.DictReader(handle))
    assert {k: v for k, v in row.items() if not k.startswith("time_")} == \
        {k: v for k, v in rows[0].items() if not k.startswith("time_")}


def run_log(printed: str) -> str:
    """The full log of the run whose output is ``printed`` (it ends naming the file)."""
    return Path(printed.rsplit("full log: ", 1)[1].strip()).read_text()


def assert_same_row(row: dict[str, str], replay: dict) -> None:
    """Every non-timing column of a CSV row equals the replayed result's field (images by content)."""
    for column, text in row.items():
        value = replay[column]
        if column.startswith("time_"):
            continue
        if column == "numbered_image":
            assert Path(text).read_bytes() == Path(value).read_bytes()
        elif text == "":
            assert value in ("", None) or value != value, column  # NaN is written as an empty cell
        elif isinstance(value, bool | str):
            assert str(value) == text, column
        else:
            assert float(text) == value, column

