"""Studies over one base experiment: loading and validation, the report's figures, and a real run
whose variants share the stages their overrides do not touch."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml
from browser import local_links, remote_links, render
from cli_runner import CliRunner

from collabot.config import load_paper, load_run_config, load_study
from collabot.errors import ConfigError
from collabot.report.study import display_frame, study_frame
from collabot.result import EpisodeResult

ROOT = Path(__file__).resolve().parents[1]


def _study(tmp_path: Path, variants: list[dict], kind: str = "ablation", **extra) -> Path:
    path = tmp_path / f"{kind}.yaml"
    smoke = str(ROOT / "configs/experiments/smoke.yaml")
    path.write_text(yaml.safe_dump({"kind": kind, "name": "tiny", "experiment": smoke,
                                    "experiment_overrides": ["tasks.0.episodes=2"], "variants": variants, **extra}))
    return path


def test_variants_are_the_base_with_their_overrides(tmp_path):
    config = load_study(_study(tmp_path, [{"name": "no refinement", "overrides": ["stages.refinement.enabled=false"]},
                                          {"name": "random", "overrides": ["stages.selection.selector=random"]}]))
    (base_name, base), (_, no_refine), (_, random) = config.runs()
    assert base_name == "base" and base.stages.refinement.enabled and not no_refine.stages.refinement.enabled
    assert random.stages.selection.selector == "random" and random.stages.grasping == base.stages.grasping
    assert [run.tasks[0].episodes for _, run in config.runs()] == [2, 2, 2]
    assert no_refine.report_dir.endswith("runs/no-refinement") and no_refine.name == "tiny-no-refinement"


def test_the_shipped_studies_load():
    for name in ("robustness", "scaling", "ablation"):
        config = load_run_config(ROOT / "configs/experiments" / f"{name}.yaml")
        assert config.kind == name and len(config.runs()) >= 3


@pytest.mark.parametrize(("variants", "kind", "field"), [
    ([{"name": "fewer", "overrides": ["tasks.0.episodes=1"]}], "ablation", "variants.0.overrides"),
    ([{"name": "reseeded", "overrides": ["seed=3"]}], "scaling", "variants.0.overrides"),
    ([{"name": "typo", "overrides": ["stages.refinement.enable=false"]}], "ablation", "variants.0.overrides"),
    ([{"name": "x +1"}, {"name": "x 1"}], "robustness", "variants.1.name"),
    ([], "ablation", "variants"),
])
def test_bad_variants_are_one_line_naming_the_field(tmp_path, variants, kind, field):
    with pytest.raises(ConfigError) as error:
        load_study(_study(tmp_path, variants, kind))
    assert f": {field}" in str(error.value) and "\n" not in str(error.value)


def test_a_paper_config_takes_a_study_of_its_own_kind(tmp_path):
    study = _study(tmp_path, [{"name": "random", "overrides": ["stages.selection.selector=random"]}])
    paper = yaml.safe_load((ROOT / "configs/experiments/paper_quick.yaml").read_text())
    for section in ("table1", "table2", "table3", "lognet", "dp_baseline"):
        entry = paper.get(section)
        if isinstance(entry, str):
            paper[section] = str(ROOT / "configs/experiments" / entry)
        elif isinstance(entry, dict):
            entry["file"] = str(ROOT / "configs/experiments" / entry["file"])
    (tmp_path / "paper.yaml").write_text(yaml.safe_dump({**paper, "ablation": str(study)}))
    assert load_paper(tmp_path / "paper.yaml").ablation.variants[0].name == "random"
    (tmp_path / "wrong.yaml").write_text(yaml.safe_dump({**paper, "robustness": str(study)}))
    with pytest.raises(ConfigError, match="robustness"):
        load_paper(tmp_path / "wrong.yaml")


def _row(task: str, episode: int, success: bool, category: str = "") -> EpisodeResult:
    return EpisodeResult(task=task, episode=episode, seed=episode, success=success, failure_category=category,
                         failure_reason=category, object_id="t", object_mass_kg=8.0, num_robots=2,
                         perception_source="cameras", selector="geometric", timings={"rollout": 10.0})


def test_study_rows_have_intervals_and_the_paired_test(tmp_path):
    config = load_study(_study(tmp_path, [{"name": "worse", "overrides": ["stages.selection.selector=random"]}]))
    base = [_row("table2", k, True) for k in range(8)] + [_row("table2", 8, False, "slip_or_drop"),
                                                          _row("table2", 9, False, "closed_chain")]
    worse = [_row("table2", k, k < 3, "" if k < 3 else "ik_infeasible") for k in range(10)]
    frame = study_frame(config, [("base", base), ("worse", worse)])
    base_row, worse_row = frame.iloc[0], frame.iloc[1]
    assert (base_row["successes"], worse_row["successes"]) == (8, 3)
    assert worse_row["only_base"] == 5 and worse_row["only_variant"] == 0
    assert worse_row["mcnemar_p"] == pytest.approx(2 / 32)
    assert worse_row["ci_low"] < 0.3 < worse_row["ci_high"]
    table = display_frame("ablation", frame)
    assert table["success [95 % CI]"].tolist() == ["8/10 · 80 % [49, 94]", "3/10 · 30 % [11, 60]"]
    assert table["Δ vs base"].tolist() == ["–", "-50 pp"] and table["McNemar p"].iloc[1] == "0.062 (5/0)"
    assert "ik_infeasible ×7" in table["failures"].iloc[1]


@pytest.mark.slow
def test_a_study_shares_stages_and_renders(tmp_path: Path, run_cli: CliRunner) -> None:
    """Two variants of one episode: a physics perturbation recomputes only the rollout and the row;
    no refinement recomputes from refinement on; the page renders in Chromium with its gallery."""
    study = _study(tmp_path, [{"name": "heavier", "factor": "mass", "level": 1.3,
                               "overrides": ["stages.perturbation.mass_scale=1.3"]},
                              {"name": "no refinement", "overrides": ["stages.refinement.enabled=false"]}],
                   kind="robustness", experiment_overrides=["tasks.0.episodes=1", "stages.perception.source=mesh"],
                   nominal={"mass": 1.0})
    report = tmp_path / "report"
    first = run_cli("run", str(study), "--set", f"report_dir={report}").stdout
    # base: 9 computed; heavier: scene … motion cached (7), rollout and row computed (2);
    # no refinement: scene … selection cached (5), refine, motion, rollout, row computed (4)
    assert "task runs: 12 cached, 15 completed" in first, first
    with open(report / "episodes.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["variant"] for row in rows] == ["base", "heavier", "no refinement"]
    assert len({row["selected_labels"] for row in rows}) == 1  # the same episode, the same selection
    study_md = (report / "study.md").read_text()
    assert "[95 % CI]" in study_md and "McNemar p" in study_md
    for name in ("study.csv", "study.tex", "rates.png", "index.html", "runs/heavier/episodes.csv",
                 "runs/no-refinement/index.html"):
        assert (report / name).is_file(), name
    assert "task runs: 27 cached" in run_cli("run", str(study), "--set", f"report_dir={report}").stdout

    page = report / "index.html"
    rendered = render(page, tmp_path / "study.png")
    assert rendered.console == []
    assert "3 of 3 episodes" in rendered.dom
    assert [link for link in local_links(page) if not (page.parent / link).exists()] == []
    assert remote_links(page) == []
    filtered = render(page, tmp_path / "filtered.png", "episodes?variant=heavier")
    assert "1 of 3 episodes" in filtered.dom and filtered.console == []
