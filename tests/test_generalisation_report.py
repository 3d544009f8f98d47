"""The generalisation benchmark's report: cells from the tasks' configs, rates with intervals."""

from __future__ import annotations

from pathlib import Path

import pytest

from collabot.config import load_experiment
from collabot.objects import FAMILIES
from collabot.report.generalisation import generalisation_tables, obstacle_placement, write_generalisation
from collabot.report.html import write_html_report
from collabot.result import EpisodeResult
from collabot.scene.options import TaskConfig

ROOT = Path(__file__).resolve().parents[1]


def _row(task: str, episode: int, success: bool, category: str = "") -> EpisodeResult:
    return EpisodeResult(task=task, episode=episode, seed=episode, success=success, failure_category=category,
                         failure_reason="" if success else "why", object_id="x", object_mass_kg=5.0, num_robots=2,
                         perception_source="cameras:geometric:simulator-poses", selector="geometric")


TASKS = [
    TaskConfig(name="bench-2", instruction="Move the bench.", object={"family": "bench"}),
    TaskConfig(name="bench-2-path", instruction="Move the bench.", object={"family": "bench"},
               motion={"translate_m": 2.2}, obstacles=[{"along": 0.5, "lateral_m": 0.8}]),
    TaskConfig(name="table-3", instruction="Move the table.", num_robots=3, num_candidates=15),
]


def test_cells_come_from_the_task_configs_with_wilson_intervals(tmp_path):
    results = [_row("bench-2", 0, True), _row("bench-2", 1, False, "planning_stage1"), _row("bench-2-path", 0, True),
               _row("table-3", 0, True), _row("table-3", 1, True)]
    tables = generalisation_tables(results, TASKS)
    cells = tables["cells"].set_index(["family", "robots", "obstacles"])
    assert cells.loc[("bench", 2, "none"), "success"] == "1/2 [9, 91]"
    assert cells.loc[("bench", 2, "none"), "failures"] == "planning_stage1 ×1"
    assert cells.loc[("bench", 2, "path"), "success"] == "1/1 [21, 100]"
    assert cells.loc[("table", 3, "none"), "rate"] == 1.0
    assert tables["overall"]["success"].iloc[0] == "4/5 [38, 96]"
    families = tables["families"].set_index("family")
    assert families.loc["bench", "success"] == "2/3 [21, 94]"
    written = write_generalisation(results, TASKS, tmp_path, "gen")
    assert {p.name for p in written} == {"generalisation.md", "generalisation.csv", "generalisation.tex",
                                         "generalisation_summary.md"}
    assert "## By families" in (tmp_path / "generalisation_summary.md").read_text()
    assert write_html_report(tmp_path).is_file()


def test_obstacles_are_placed_by_their_share_of_the_path():
    task = TaskConfig(name="t", instruction="Move the table.", motion={"translate_m": 2.4},
                      obstacles=[{"along": 0.0, "lateral_m": 1.3}, {"along": 1.0, "lateral_m": -1.3}])
    assert obstacle_placement(task) == "start+goal"
    assert obstacle_placement(TASKS[0]) == "none"


def test_results_of_a_task_the_config_lacks_are_refused():
    with pytest.raises(ValueError, match="results of tasks the config does not hold: chair-9"):
        generalisation_tables([_row("chair-9", 0, True)], TASKS)


def test_the_benchmark_config_spans_families_team_sizes_and_obstacles():
    config = load_experiment(ROOT / "configs" / "experiments" / "generalisation.yaml")
    tasks = [entry.task for entry in config.tasks]
    assert sum(entry.episodes for entry in config.tasks) >= 60
    assert {t.num_robots for t in tasks} == {2, 3, 4, 6}
    assert {obstacle_placement(t) for t in tasks} == {"none", "start", "path", "goal"}
    # every family but the closed cabinet, which has no edge a parallel-jaw gripper can pinch
    assert set(FAMILIES) - {"cabinet"} == {t.object.family for t in tasks} - {"table"}
    assert config.layout == "generalisation" and config.failure_visuals
