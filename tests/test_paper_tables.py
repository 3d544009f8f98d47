"""The paper-tables flow: its config, the combined tables (bold best cells, LaTeX), the deployments
file, and a tiny run end to end twice (the second computes nothing) with its Prefect artifacts."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from cli_runner import ROOT, CliRunner

from collabot.config import PaperConfig, load_paper
from collabot.errors import ConfigError
from collabot.report.paper import (
    PAPER_TIMINGS,
    PaperTable,
    best_in_columns,
    best_in_rows,
    cell_value,
    timing_table,
    write_paper_tables,
)
from collabot.result import EpisodeResult


def _result(task: str, success: bool, timings: dict[str, float]) -> EpisodeResult:
    return EpisodeResult(task=task, episode=0, seed=0, success=success,
                         failure_category="" if success else "ik_infeasible", failure_reason="", object_id="o",
                         object_mass_kg=8.0, num_robots=2,
                         perception_source="mesh", selector="geometric", timings=timings)


def test_quick_config_shrinks_table3_and_keeps_the_other_sections():
    config = load_paper(ROOT / "configs/experiments/paper_quick.yaml")
    assert [entry.episodes for entry in config.table3.tasks] == [2] * 5
    assert config.table3.videos == 0 and config.table3.runner.kind == "processes"
    assert [scene.label for scene in config.table1.scenes] == ["TABLE-2", "TABLE-3", "Tilted TABLE", "CHAIR"]
    assert len(config.table2.views) == 3 and config.lognet.name == "quick"
    full = load_paper(ROOT / "configs/experiments/paper.yaml", ["table3.seed=4", "dp_baseline.experiment.seed=4"])
    assert [entry.episodes for entry in full.table3.tasks] == [10] * 5 and full.table3.seed == 4
    assert full.report_path == Path("reports/paper")


def test_a_section_of_the_wrong_kind_or_form_is_a_one_line_error_naming_it(tmp_path):
    folder = ROOT / "configs/experiments"
    good = {"kind": "paper", "name": "p", "table1": str(folder / "table1.yaml"), "table2": str(folder / "table2.yaml"),
            "table3": str(folder / "table3.yaml"), "lognet": str(ROOT / "configs/training/quick.yaml")}
    cases = {"table1": str(folder / "table2.yaml"), "lognet": {"file": str(folder / "table1.yaml")},
             "table2": {"file": str(folder / "table2.yaml"), "extra": 1},
             "table3": {"file": str(folder / "table3.yaml"), "overrides": "tasks.0.episodes=1"}}
    for section, entry in cases.items():
        path = tmp_path / f"case_{section}.yaml"
        path.write_text(yaml.safe_dump({**good, section: entry}))
        with pytest.raises(ConfigError) as error:
            load_paper(path)
        assert error.value.field is not None and error.value.field.startswith(section), str(error.value)
    missing = {key: value for key, value in good.items() if key != "table2"}
    (tmp_path / "missing.yaml").write_text(yaml.safe_dump(missing))
    with pytest.raises(ConfigError, match="table2"):
        load_paper(tmp_path / "missing.yaml")


def test_the_diffusion_policy_section_must_evaluate_table3s_episodes(tmp_path):
    full = load_paper(ROOT / "configs/experiments/paper.yaml")
    assert full.dp_baseline is not None and full.dp_baseline.experiment.tasks == full.table3.tasks
    assert load_paper(ROOT / "configs/experiments/paper_quick.yaml").dp_baseline is None
    data = yaml.safe_load((ROOT / "configs/experiments/paper.yaml").read_text())
    folder = ROOT / "configs/experiments"
    data.update({key: str(folder / value) for key, value in data.items() if key.startswith("table")
                 and isinstance(value, str)}, lognet=str(ROOT / "configs/training/small.yaml"),
                dp_baseline={"file": str(ROOT / "configs/baselines/dp_cpu.yaml"), "overrides": ["experiment.seed=5"]})
    data["table3"]["file"] = str(folder / "table3.yaml")
    data["ablation"] = str(folder / "ablation.yaml")
    (tmp_path / "other_seed.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="table3's episodes"):
        load_paper(tmp_path / "other_seed.yaml")
    data["dp_baseline"] = str(folder / "table3.yaml")
    (tmp_path / "wrong_kind.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as error:
        load_paper(tmp_path / "wrong_kind.yaml")
    assert error.value.field == "dp_baseline"


def test_cells_are_read_as_the_numbers_they_stand_for():
    assert cell_value("7/10") == 0.7 and cell_value("68 %") == 0.68
    assert cell_value("7/10 [40, 89]") == 0.7 and cell_value("68 % [54, 79]") == 0.68
    assert cell_value("0.32 / 0.035 / 1.85") == 1.85 and cell_value("1.49 ± 0.61 (3/3)") == 1.49
    assert math.isnan(cell_value("infeasible")) and math.isnan(cell_value("–"))
    frame = pd.DataFrame({"scene": ["a", "b"], "x": ["0.1 / 0.2 / 3.00", "0.1 / 0.2 / 1.00"],
                          "y": ["0.1 / 0.2 / 2.00", "0.1 / 0.2 / infeasible"]})
    assert best_in_rows(frame, ["x", "y"], higher=False) == ((0, "y"), (1, "x"))
    assert best_in_columns(frame, ["x", "y"], higher=False) == ((1, "x"), (0, "y"))
    tied = pd.DataFrame({"m": ["a", "b", "c"], "Tbl": ["2/2", "2/2", "1/2"]})
    assert best_in_columns(tied, ["Tbl"], higher=True) == ((0, "Tbl"), (1, "Tbl"))


def test_timing_table_sums_each_columns_stages_and_adds_the_papers_row():
    results = [_result("tbl", True, {"selection": 1.0, "refine": 2.0, "ik": 1.0, "stage1": 3.0, "model": 1.0}),
               _result("tbl", False, {"selection": 3.0, "refine": 4.0}),
               _result("chr", True, {"selection": 5.0, "stage2": 8.0})]
    table = timing_table(results).set_index("task")
    assert list(table.index) == ["tbl", "chr", "all", "paper (Align)"]
    assert table.loc["tbl", "VLM / selection"] == 2.0 and table.loc["tbl", "collaborative grasp"] == 3.5
    assert table.loc["tbl", "stage 1"] == 4.0  # the one episode that planned: model + stage 1
    assert math.isnan(table.loc["tbl", "stage 2"]) and table.loc["all", "stage 2"] == 8.0
    assert table.loc["all", "episodes"] == 3 and table.loc["paper (Align)", "episodes"] == "–"
    assert table.loc["paper (Align)", "stage 2"] == PAPER_TIMINGS["stage 2"]


def test_every_table_is_written_as_markdown_csv_and_booktabs_latex_with_its_best_cell_bold(tmp_path):
    frame = pd.DataFrame({"method": ["paper", "ours"], "Tbl": ["8/10", "9/10"], "time": [1.25, math.nan]})
    tables = [PaperTable("table3", "Table III", frame, "note", best_in_columns(frame, ["Tbl"], higher=True))]
    files = write_paper_tables(tables, tmp_path, "quick", "preamble")
    assert {f.name for f in files} == {"table3.md", "table3.csv", "table3.tex", "index.md"}
    tex = (tmp_path / "table3.tex").read_text()
    assert r"\toprule" in tex and r"\bottomrule" in tex and r"\textbf{9/10}" in tex and r"\textbf{8/10}" not in tex
    assert "1.25" in tex and "–" in tex  # floats with two decimals, NaN as a dash
    markdown = (tmp_path / "table3.md").read_text()
    assert markdown.startswith("# Table III\n") and "| 1.25   |" in markdown and "| –      |" in markdown
    assert pd.read_csv(tmp_path / "table3.csv")["Tbl"].tolist() == ["8/10", "9/10"]
    index = (tmp_path / "index.md").read_text()
    assert index.startswith("# quick") and "## Table III" in index and "preamble" in index


def test_the_deployments_file_names_real_flows_valid_parameters_and_a_nightly_cron():
    from prefect.client.schemas.schedules import CronSchedule

    from flows.nightly_benchmark import nightly_benchmark
    from flows.paper_tables import paper_tables

    spec = yaml.safe_load((ROOT / "prefect.yaml").read_text())
    deployments = {d["name"]: d for d in spec["deployments"]}
    assert set(deployments) == {"quick", "full", "default"}
    flows = {"flows/paper_tables.py:paper_tables": paper_tables, "flows/nightly_benchmark.py:nightly_benchmark":
             nightly_benchmark}
    for deployment in deployments.values():
        flow = flows[deployment["entrypoint"]]
        assert flow.validate_parameters(deployment["parameters"]) == deployment["parameters"]
        assert (ROOT / deployment["parameters"]["config"]).is_file()
        assert deployment["work_pool"]["name"] == "collabot"
    assert paper_tables.name == "paper-tables" and nightly_benchmark.name == "nightly-benchmark"
    (schedule,) = deployments["default"]["schedules"]
    CronSchedule(cron=schedule["cron"], timezone=schedule["timezone"])  # raises on a bad expression
    assert "schedules" not in deployments["quick"] and "schedules" not in deployments["full"]
    assert isinstance(load_paper(ROOT / deployments["full"]["parameters"]["config"]), PaperConfig)


def _tiny_paper(tmp_path: Path) -> Path:
    """Every section at its smallest: one scene, one view, one episode, a three-object dataset."""
    stages = {"perception": {"source": "mesh"}, "grasping": {"source": "analytic"}}
    sections = {
        "table1": {"kind": "grasp_selection", "name": "t1",
                   "scenes": [{"label": "TABLE-2", "task": str(ROOT / "configs/tasks/table2.yaml"), "seed": 3}],
                   "stages": stages},
        "table2": {"kind": "prompt_ablation", "name": "t2", "selectors": ["geometric", "random"],
                   "views": [{"label": "view 1", "task": str(ROOT / "configs/tasks/table2_views.yaml"), "seed": 11}],
                   "stages": stages},
        "table3": {"name": "t3", "tasks": [{"task": str(ROOT / "configs/tasks/table2.yaml"), "episodes": 1}],
                   "stages": stages, "layout": "table3"},
    }
    dataset = yaml.safe_load((ROOT / "configs/datasets/small.yaml").read_text())
    dataset["objects"]["families"] = {"table_rect": {"count": 2}, "bench": {"count": 1}}
    dataset["output_dir"] = str(tmp_path / "data")
    sections["dataset"] = dataset
    sections["lognet"] = {"kind": "training", "name": "tiny", "dataset": str(tmp_path / "dataset.yaml"), "epochs": 1,
                          "batch_size": 8, "threads": 1, "model": {"point_dims": [32, 64, 128], "head_dims": [64]},
                          "output_dir": str(tmp_path / "models")}
    for name, data in sections.items():
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(data))
    # a robustness section on table3's episode: its base row is table3's, cached; the level reruns the rollout
    robustness = {"kind": "robustness", "name": "rob", "experiment": str(tmp_path / "table3.yaml"),
                  "nominal": {"friction": 1.0},
                  "variants": [{"name": "friction 0.5", "factor": "friction", "level": 0.5,
                                "overrides": ["stages.perturbation.friction=0.5"]}]}
    (tmp_path / "robustness.yaml").write_text(yaml.safe_dump(robustness))
    paper = {"kind": "paper", "name": "tiny_paper", "report_dir": str(tmp_path / "report"),
             **{name: f"{name}.yaml" for name in ("table1", "table2", "table3", "lognet", "robustness")}}
    (tmp_path / "paper.yaml").write_text(yaml.safe_dump(paper))
    return tmp_path / "paper.yaml"


ARTIFACTS = """
import asyncio, json
from prefect.client.orchestration import get_client
from prefect.client.schemas.filters import ArtifactFilter, ArtifactFilterKey
async def main():
    async with get_client() as client:
        found = await client.read_latest_artifacts(artifact_filter=ArtifactFilter(
            key=ArtifactFilterKey(like_="tiny-paper-")))
        print(json.dumps({a.key: {"type": a.type, "data": a.data} for a in found}))
asyncio.run(main())
"""


@pytest.mark.slow
def test_a_tiny_paper_run_writes_every_table_then_recomputes_nothing(tmp_path: Path, run_cli: CliRunner) -> None:
    config, report = _tiny_paper(tmp_path), tmp_path / "report"

    # the first run, watched: the index is rewritten after each section, so a long run shows what is done
    with open(tmp_path / "console.txt", "w") as console:
        running = subprocess.Popen(run_cli.command("run", config), cwd=ROOT, env=run_cli.env(),
                                   stdout=console, stderr=subprocess.STDOUT)
        seen = set()
        while running.poll() is None:
            if (report / "index.md").is_file():
                seen.add((report / "index.md").read_text())
            time.sleep(0.2)
    first = (tmp_path / "console.txt").read_text()
    assert running.returncode == 0, first[-3000:]
    partial = [text for text in seen if "*Partial report: still running table3, lognet, robustness.*" in text]
    assert partial and all("## Table II:" in text and "## Table III" not in text for text in partial)
    assert "[tiny_paper sections] 5/5 sections (0 cached)" in first and "[t3 table2] 1/1 episodes" in first
    assert "Partial report" not in (report / "index.md").read_text()
    for key in ("table1", "table2", "table3", "failures", "timings", "lognet"):
        for suffix in ("md", "csv", "tex"):
            assert (report / f"{key}.{suffix}").stat().st_size > 0, f"{key}.{suffix}"
    for plot in ("success_per_task", "timings", "f_max_per_selector", "lognet_training"):
        assert (report / f"{plot}.png").read_bytes()[:4] == b"\x89PNG"
    for section in ("table1/table1.md", "table2/table2.md", "table3/success.md", "lognet/eval.md"):
        assert (report / section).is_file(), section
    index = (report / "index.md").read_text()
    assert "## Table I:" in index and "## Component timings" in index and "## LoGNet" in index
    assert "## Robustness study" in index and "[95 % CI]" in index
    robustness = pd.read_csv(report / "robustness" / "episodes.csv")
    assert robustness["variant"].tolist() == ["base", "friction 0.5"]
    assert robustness["selected_labels"].nunique() == 1  # the base row is table3's episode
    assert (report / "index.html").is_file() and (report / "robustness" / "index.html").is_file()
    assert (report / "lognet" / "index.html").is_file()  # every section's page is written by its run
    assert "nothing recomputed" not in first
    provenance = json.loads((report / "provenance.json").read_text())
    assert provenance["run"]["task_runs"]["Completed"] > 0 and provenance["run"]["seconds"] > 0
    assert set(provenance["configs"]) == {"paper", "table1", "table2", "table3", "lognet", "robustness"}
    success = pd.read_csv(report / "table3.csv")
    assert success["method"].tolist()[-1] == "CollaBot (ours)"
    assert success["table2"].iloc[-1] in ("0/1 [0, 79]", "1/1 [21, 100]")

    second = run_cli("run", config, timeout=1200).stdout
    assert "nothing recomputed: every task result came from the cache" in second
    assert json.loads((report / "provenance.json").read_text())["run"]["task_runs"].get("Completed", 0) == 0
    assert (report / "table3.csv").read_text() == success.to_csv(index=False)

    done = subprocess.run([sys.executable, "-c", ARTIFACTS], cwd=ROOT, env=run_cli.env(), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    artifacts = json.loads(done.stdout.strip().splitlines()[-1])
    assert {f"tiny-paper-{key}" for key in ("table1", "table2", "table3", "failures", "timings", "lognet", "index",
                                            "robustness", "page")} \
        <= set(artifacts)
    assert artifacts["tiny-paper-table3"]["type"] == "table"
    # a link artifact (Prefect stores it as Markdown): the page, by its file URI
    assert f"({(report / 'index.html').resolve().as_uri()})" in artifacts["tiny-paper-page"]["data"]
    rows = json.loads(artifacts["tiny-paper-table3"]["data"])
    assert rows[-1]["method"] == "CollaBot (ours)"
