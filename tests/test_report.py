"""Episode report files: one CSV row per episode, success counts and failure categories per task."""

from __future__ import annotations

import csv

from collabot.report import success_table, write_episode_report
from collabot.result import EpisodeResult


def result(episode: int, success: bool, category: str = "") -> EpisodeResult:
    return EpisodeResult(task="table2", episode=episode, seed=episode, success=success, failure_category=category,
                         failure_reason="", object_id="table-x", object_mass_kg=7.0, num_robots=2,
                         perception_source="cameras:geometric", selector="geometric", sim_time_s=60.0,
                         timings={"perception": 2.0, "capture": 1.0, "rollout": 20.0})


def test_report_counts_successes_and_names_failures(tmp_path):
    results = [result(0, True), result(1, False, "slip_or_drop"), result(2, True)]
    table = success_table(results)
    row = table.iloc[0]
    assert row["success"] == "2/3" and row["failures"] == "slip_or_drop ×1"
    assert row["mean time [s]"] == 22.0  # capture is part of perception, not counted twice
    paths = write_episode_report(results, tmp_path / "out", "demo")
    assert [p.name for p in paths] == ["episodes.csv", "success.md", "perception.md"]
    with open(paths[0]) as handle:
        rows = list(csv.DictReader(handle))
    assert [r["success"] for r in rows] == ["True", "False", "True"]
    assert "time_rollout_s" in rows[0] and "2/3" in paths[1].read_text()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["episodes.csv", "perception.md", "success.md"]
