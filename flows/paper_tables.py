"""``collabot run configs/experiments/paper_quick.yaml``: every table of the paper in one run.

The four sections are the project's own flows, run as subflows with their reports under
``<report_dir>/<section>/``: Table I (grasp selection), Table II (prompt ablation), Table III with
its failure analysis and component timings (the episode experiment) and the LoGNet comparison
(dataset, training, evaluation). Every stage below them is a cached task, so a second run with
the same config recomputes nothing and only rewrites the combined report: each table in Markdown,
CSV and LaTeX, the plots, ``index.md``, ``provenance.json`` (with this run's wall time and task
states), and the same tables as Prefect table artifacts.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from prefect import flow, get_run_logger
from prefect.artifacts import create_link_artifact, create_markdown_artifact, create_table_artifact
from prefect.runtime import flow_run

from collabot.config import PaperConfig, load_paper
from collabot.provenance import code_version, write_provenance
from collabot.report.dp_baseline import METHOD as DP_METHOD
from collabot.report.episodes import episodes_frame
from collabot.report.grasp_selection import candidates_footer, candidates_frame, selections_frame, table1_frame
from collabot.report.html import write_html_report
from collabot.report.paper import (
    TIMING_FOOTER,
    PaperTable,
    best_in_columns,
    best_in_rows,
    timing_table,
    write_paper_tables,
)
from collabot.report.paper_plots import plot_f_max, plot_success, plot_timings, plot_training
from collabot.report.prompt_ablation import table2_frame
from collabot.report.study import FOOTERS, display_frame
from collabot.report.table3 import FAILURE_FOOTER, SUCCESS_FOOTER, failure_layout, measured_success_layout
from collabot.study_options import STUDY_KINDS, StudyConfig
from flows.dp_baseline import run_dp_baseline
from flows.experiment import ExperimentOutcome, run_experiment
from flows.grasp_selection import GraspSelectionOutcome, grasp_selection_flow, load_providers
from flows.progress import Tracker
from flows.prompt_ablation import PromptAblationOutcome, prompt_ablation_flow
from flows.study import StudyOutcome, run_study
from flows.train_lognet import train_lognet_flow


@dataclass(frozen=True)
class PaperOutcome:
    """The files written, every section's task-run states together, and the run's wall time."""

    report_files: list[str]
    task_states: dict[str, int]
    seconds: float

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def sections(config: PaperConfig) -> PaperConfig:
    """``config`` with each section's report in its subfolder of the paper's report folder."""
    folder = config.report_path
    update = {name: getattr(config, name).model_copy(update={"report_dir": str(folder / name)})
              for name in ("table1", "table2", "table3", "lognet")}
    if config.dp_baseline is not None:  # its row joins this report's Table III, beside table3's
        update["dp_baseline"] = config.dp_baseline.model_copy(
            update={"report_dir": str(folder / "dp_baseline"), "collabot_episodes": ""})
    for name in STUDY_KINDS:
        if getattr(config, name) is not None:
            update[name] = getattr(config, name).model_copy(update={"report_dir": str(folder / name)})
    return config.model_copy(update=update)


STUDY_TITLES = {"ablation": "Ablations", "robustness": "Robustness study", "scaling": "Team-size study"}


def study_tables(config: StudyConfig, study: StudyOutcome) -> list[PaperTable]:
    """A study's table (every row over all its tasks) as a section of the paper report."""
    frame = study.frame
    overall = frame.loc[frame["task"] == "all"] if (frame["task"] == "all").any() else frame
    table = display_frame(config.kind, overall.reset_index(drop=True))
    footer = FOOTERS[config.kind] + f" Per task, plots and episodes: `{config.kind}/index.html`."
    return [PaperTable(config.kind, STUDY_TITLES[config.kind], table, footer)]


def table1_tables(table1: GraspSelectionOutcome) -> list[PaperTable]:
    """Table I, with the lowest f_max of each row in bold."""
    t1 = table1_frame(table1.scenes)
    ours1 = [c for c in t1.columns if c not in ("scene", "N / K", "failure") and not c.startswith("paper ")]
    return [PaperTable("table1", "Table I: grasp selection, ω / MSV / f_max", t1,
                       "Lowest f_max of a row in bold. Definitions and the check on `optimal`: `table1/table1.md`; "
                       "long format: `table1/selections.csv`.", best_in_rows(t1, ours1, higher=False))] + (
        [PaperTable("candidates", "Table I's scenes: physically valid candidates per source",
                    candidates_frame(table1.scenes), candidates_footer("table1/candidates.csv"))]
        if any(scene.candidate_checks for scene in table1.scenes) else [])


def table2_tables(config: PaperConfig, table2: PromptAblationOutcome) -> list[PaperTable]:
    """Table II, with the lowest mean f_max of each column in bold."""
    t2 = table2_frame(table2.outcomes, bool(config.table2.providers))
    ours2 = [c for c in t2.columns[1:] if not c.startswith("paper ")]
    return [PaperTable("table2", "Table II: prompt ablation, f_max mean ± std (successes)", t2,
                       "Lowest mean f_max of a column in bold. Definitions: `table2/table2.md`; per view: "
                       "`table2/ablation.csv`.", best_in_columns(t2, ours2, higher=False))]


def table3_tables(table3: ExperimentOutcome, dp_episodes: pd.DataFrame | None = None) -> list[PaperTable]:
    """Table III (with the Diffusion Policy's measured row when ``dp_episodes`` are given), the
    failure analysis and the component timings."""
    measured = [("CollaBot (ours)", episodes_frame(table3.results))]
    if dp_episodes is not None:
        measured.append((DP_METHOD, dp_episodes))
    success = measured_success_layout(measured)
    timings = timing_table(table3.results)
    return [
        PaperTable("table3", "Table III: success per task", success, SUCCESS_FOOTER + (
            f" *{DP_METHOD}*: measured on the same episodes (`dp_baseline/`; demonstrations and training "
            "budget: `dp_baseline/training.md`)." if dp_episodes is not None else ""),
                   best_in_columns(success, list(success.columns[1:]), higher=True)),
        PaperTable("failures", "Failure analysis", failure_layout(table3.results), FAILURE_FOOTER),
        PaperTable("timings", "Component timings [s]", timings, TIMING_FOOTER,
                   best_in_columns(timings.iloc[:-1], list(timings.columns[2:]), higher=False)),
    ]


def lognet_tables(lognet: pd.DataFrame) -> list[PaperTable]:
    """The LoGNet comparison, with the highest valid % in bold."""
    return [PaperTable("lognet", "LoGNet against the whole-view and analytic baselines", lognet,
                       "Highest valid % in bold. Definitions and the training budget: `lognet/eval.md`; curves: "
                       "`lognet/training.csv`.", best_in_columns(lognet, ["valid %"], higher=True))]


def paper_table_list(config: PaperConfig, table1: GraspSelectionOutcome, table2: PromptAblationOutcome,
                     table3: ExperimentOutcome, lognet: pd.DataFrame,
                     dp_episodes: pd.DataFrame | None = None) -> list[PaperTable]:
    """The report's tables in the paper's order, each with the cells it sets in bold (Table III with
    the Diffusion Policy's measured row when ``dp_episodes`` are given)."""
    return (table1_tables(table1) + table2_tables(config, table2) + table3_tables(table3, dp_episodes)
            + lognet_tables(lognet))


def artifact_key(name: str, table: str) -> str:
    """A Prefect artifact key (lowercase letters, digits, dashes): one per config and table, so
    that every run of the same config is a new version of the same artifacts."""
    text = f"{name}-{table}".lower()
    return "-".join("".join(ch if ch.isalnum() else " " for ch in text).split())


def _records(frame: pd.DataFrame) -> list[dict]:
    """Rows for a table artifact: NaN (not JSON) as None."""
    return [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
            for row in frame.to_dict(orient="records")]


def run_name() -> str:
    """``paper-tables-<config name>``, from a config or the path a deployment passes."""
    config = flow_run.parameters.get("config")
    return f"paper-tables-{Path(config).stem if isinstance(config, str) else getattr(config, 'name', 'config')}"


@flow(name="paper-tables", flow_run_name=run_name, log_prints=True)
def paper_tables(config: PaperConfig | str) -> PaperOutcome:
    """Run the four sections (and the Diffusion Policy baseline when configured), then write the
    combined report, plots, provenance and artifacts.

    ``config`` is a PaperConfig or the path of its YAML (what a deployment passes).
    """
    logger = get_run_logger()
    started = time.perf_counter()
    if isinstance(config, str):
        config = load_paper(Path(config))
    config = sections(config)
    # a missing key or SDK stops the run before any section computes
    load_providers(config.table1.providers + config.table2.providers
                   + ([config.table3.stages.selection.provider] if config.table3.stages.selection.provider else []))
    folder = config.report_path
    episodes = sum(entry.episodes for entry in config.table3.tasks)
    preamble = (f"Config `{config.name}`: {len(config.table1.scenes)} Table I scenes, {len(config.table2.views)} "
                f"Table II views, {episodes} Table III episodes over {len(config.table3.tasks)} tasks, LoGNet "
                f"`{config.lognet.name}` ({config.lognet.epochs} epochs on `{config.lognet.dataset}`). "
                + (f"Diffusion Policy baseline `{config.dp_baseline.name}` "
                   f"({config.dp_baseline.demonstrations.demos_per_task} demonstrations per task, budget in "
                   "`dp_baseline/training.md`). " if config.dp_baseline else "")
                + f"VLM providers: {', '.join(config.table1.providers + config.table2.providers) or 'none'}. "
                f"Code {code_version()}; machine, packages and this run's time: `provenance.json`.")
    title = f"{config.name}: the paper's tables"
    studies = [name for name in STUDY_KINDS if getattr(config, name) is not None]
    names = ["table1", "table2", "table3", "lognet"] + (["dp_baseline"] if config.dp_baseline else []) + studies
    tracker = Tracker(f"{config.name} sections", len(names), "sections")
    done: dict[str, list[PaperTable]] = {}

    def finished(name: str, tables: list[PaperTable], cached: bool) -> None:
        """Rewrite the index with the sections done so far, so a long or stopped run shows them."""
        done[name] = tables
        pending = [n for n in names if n not in done]
        if pending:
            write_paper_tables([t for n in names for t in done.get(n, [])], folder, title,
                               preamble + f"\n\n*Partial report: still running {', '.join(pending)}.*")
        tracker.tick(cached, name)

    table1 = grasp_selection_flow(config.table1)
    finished("table1", table1_tables(table1), table1.computed == 0)
    table2 = prompt_ablation_flow(config.table2)
    finished("table2", table2_tables(config, table2), table2.computed == 0)
    table3 = run_experiment(config.table3)
    finished("table3", table3_tables(table3), table3.computed == 0)
    lognet = train_lognet_flow(config.lognet)
    finished("lognet", lognet_tables(pd.read_csv(config.lognet.report_path / "eval.csv")), lognet.computed == 0)
    baseline = run_dp_baseline(config.dp_baseline) if config.dp_baseline is not None else None
    dp_episodes = pd.DataFrame([dataclasses.asdict(e) for e in baseline.episodes]) if baseline else None
    if baseline is not None:  # its row joins Table III in the final report
        finished("dp_baseline", [], baseline.computed == 0)
    study_runs = {name: run_study(getattr(config, name)) for name in studies}
    for name, study in study_runs.items():
        finished(name, study_tables(getattr(config, name), study), study.computed == 0)
    states = Counter(table1.task_states) + Counter(table2.task_states) + Counter(table3.task_states) \
        + Counter(lognet.task_states) + Counter(baseline.task_states if baseline else {})
    for study in study_runs.values():
        states += Counter(study.task_states)
    outcome_files = table1.report_files + table2.report_files + table3.report_files + [lognet.report] \
        + (baseline.report_files if baseline else [])
    tables = paper_table_list(config, table1, table2, table3, pd.read_csv(config.lognet.report_path / "eval.csv"),
                              dp_episodes) + [t for name in studies for t in done[name]]
    files = write_paper_tables(tables, folder, title, preamble)
    files += [plot_success(episodes_frame(table3.results), folder / "success_per_task.png"),
              plot_timings(next(t.frame for t in tables if t.key == "timings"), folder / "timings.png"),
              plot_training(pd.read_csv(config.lognet.report_path / "training.csv"), folder / "lognet_training.png")]
    if table1.scenes:
        files.append(plot_f_max(selections_frame(table1.scenes), folder / "f_max_per_selector.png"))
    seconds = time.perf_counter() - started
    sections_run = {"paper": config, "table1": config.table1, "table2": config.table2, "table3": config.table3,
                    "lognet": config.lognet, **({"dp_baseline": config.dp_baseline} if config.dp_baseline else {}),
                    **{name: getattr(config, name) for name in studies}}
    files.append(write_provenance(folder, sections_run,
                                  run={"seconds": round(seconds, 1), "task_runs": dict(states)}))
    for table in tables:
        create_table_artifact(table=_records(table.frame), key=artifact_key(config.name, table.key),
                              description=f"{config.name}: {table.title}")
    create_markdown_artifact(markdown=(folder / "index.md").read_text(), key=artifact_key(config.name, "index"),
                             description=f"{config.name}: every table")
    page = write_html_report(folder)
    files.append(page)
    create_link_artifact(link=page.resolve().as_uri(), link_text=f"{config.name}: the report page (index.html)",
                         key=artifact_key(config.name, "page"), description=f"{config.name}: every table, plot "
                         "and episode on one offline page")
    logger.info("paper tables %s in %.0f s; task runs: %s", config.name, seconds, dict(states))
    return PaperOutcome([str(f) for f in files] + outcome_files, dict(states), seconds)
