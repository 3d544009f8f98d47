"""Table III (success per task) and the failure analysis, in the paper's layout, beside its numbers.

The paper reports one row per method and one column per task (successes out of 10, and the
overall rate), and a failure breakdown in four causes. Our failure categories are finer
(PROTOCOL.md's ten checks); each maps to the paper's cause it belongs to, and the table keeps
both, so nothing is hidden in a merged count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from collabot.artifacts import atomic_write_text
from collabot.report.episodes import episodes_frame
from collabot.report.latex import write_latex_table
from collabot.report.markdown import write_csv
from collabot.report.paper import cell_value
from collabot.report.statistics import wilson_interval
from collabot.result import EpisodeResult

# task config name -> (the paper's column, CollaBot's successes out of 10, Diffusion Policy's)
PAPER_TASKS = {"tbl": ("Tbl", 8, 0), "chr": ("Chr", 7, 0), "flip_chr": ("Flip Chr", 6, 0),
               "align": ("Align", 9, 0), "tbl3": ("Tbl-3", 6, 0)}
PAPER_EPISODES = 10
# our failure category -> the paper's failure cause (its four, and what it had none of)
PAPER_CAUSES = {
    "slip_or_drop": "unstable local grasp", "local_grasp": "unstable local grasp",
    "ik_infeasible": "collaborative-grasp IK infeasible",
    "planning_stage1": "planning (collision)", "planning_stage2": "planning (collision)",
    "collision": "planning (collision)", "closed_chain": "closed-chain violation",
    "perception": "other", "vlm_error": "other", "constraint": "other", "pose_error": "other",
}
PAPER_FAILURES = {"unstable local grasp": 3, "collaborative-grasp IK infeasible": 4, "planning (collision)": 6,
                  "closed-chain violation": 1, "other": 0}


def _column(task: str) -> str:
    return PAPER_TASKS[task][0] if task in PAPER_TASKS else task


def success_layout(results: Sequence[EpisodeResult], method: str = "CollaBot (ours)") -> pd.DataFrame:
    """Rows: the paper's CollaBot and Diffusion Policy, then ours; columns: tasks then overall."""
    return measured_success_layout([(method, episodes_frame(results))])


def measured_success_layout(measured: Sequence[tuple[str, pd.DataFrame]]) -> pd.DataFrame:
    """The paper's two rows, then one row per ``(method, episodes)``: a frame with ``task`` and
    ``success`` columns (an ``episodes.csv``). Columns: the tasks in order of first appearance, then overall."""
    tasks = list(dict.fromkeys(task for _, frame in measured for task in frame["task"]))
    columns = [_column(t) for t in tasks]
    rows = []
    for name, index in (("CollaBot (paper)", 1), ("Diffusion Policy (paper)", 2)):
        cells = {_column(t): f"{PAPER_TASKS[t][index]}/{PAPER_EPISODES}" if t in PAPER_TASKS else "–" for t in tasks}
        known = [t for t in tasks if t in PAPER_TASKS]
        total = sum(PAPER_TASKS[t][index] for t in known)
        cells["overall"] = f"{100 * total / (PAPER_EPISODES * len(known)):.0f} %" if known else "–"
        rows.append({"method": name, **cells})
    for method, frame in measured:  # measured rows carry their 95 % Wilson intervals
        ours = {_column(t): "–" for t in tasks}
        for task, group in frame.groupby("task", sort=False):
            ours[_column(task)] = wilson_interval(int(group["success"].sum()), len(group)).count_text()
        ours["overall"] = wilson_interval(int(frame["success"].sum()), len(frame)).percent_text()
        rows.append({"method": method, **ours})
    return pd.DataFrame(rows, columns=["method", *columns, "overall"])


def failure_layout(results: Sequence[EpisodeResult]) -> pd.DataFrame:
    """One row per failure category of ours: the paper's cause it maps to, our count, the paper's count."""
    frame = episodes_frame(results)
    failed = frame.loc[~frame["success"]]
    counts = failed["failure_category"].value_counts()
    episodes = len(frame)
    rows = []
    for cause, paper in PAPER_FAILURES.items():
        categories = [c for c, mapped in PAPER_CAUSES.items() if mapped == cause]
        ours = {c: int(counts.get(c, 0)) for c in categories}
        per_task = failed.loc[failed["failure_category"].isin(categories)].groupby("task", sort=False).size()
        rows.append({
            "paper cause": cause, "paper": paper, "ours": sum(ours.values()),
            "ours, of episodes [95 % CI]": wilson_interval(sum(ours.values()), episodes).percent_text(),
            "our categories": ", ".join(f"{c} ×{n}" for c, n in ours.items() if n) or "–",
            "tasks": ", ".join(f"{_column(t)} ×{n}" for t, n in per_task.items()) or "–",
        })
    rows.append({"paper cause": "total", "paper": sum(PAPER_FAILURES.values()), "ours": len(failed),
                 "ours, of episodes [95 % CI]": wilson_interval(len(failed), episodes).percent_text(),
                 "our categories": "", "tasks": ""})
    return pd.DataFrame(rows)


SUCCESS_FOOTER = ("Successes out of the episodes run per task (PROTOCOL.md: 10 = 5 object instances × 2 robot "
                  "placements) and the overall rate. The paper's rows are its Table III, which gives no "
                  "intervals; ours come from `episodes.csv` of this run (checks and their order: PROTOCOL.md), "
                  "each with its 95 % Wilson interval in percent in brackets (10 episodes leave a task's rate "
                  "uncertain by about ±25 points, 50 the overall one by about ±13).")
FAILURE_FOOTER = ("Each failed episode counts once, under the first check it failed (PROTOCOL.md's order); our "
                  "categories are mapped to the paper's four causes; *of episodes*: our count as a share of all "
                  "episodes with its 95 % Wilson interval. `planning (collision)` includes plans that "
                  "were not found and contacts over 50 N in simulation. The reasons per episode are in "
                  "`episodes.csv` (`failure_reason`).")


def write_table3(results: Sequence[EpisodeResult], folder: Path, title: str) -> list[Path]:
    """``success.{md,csv,tex}`` and ``failures.{md,csv}`` in ``folder`` (atomically)."""
    folder = Path(folder)
    success = success_layout(results)
    failures = failure_layout(results)
    bold = [(best_row(success, c), c) for c in success.columns[1:]]
    markdown = (f"# {title}: success (Table III)\n\n{success.to_markdown(index=False)}\n\n{SUCCESS_FOOTER}\n")
    failure_md = (f"# {title}: failure analysis\n\n{failures.to_markdown(index=False)}\n\n{FAILURE_FOOTER}\n")
    return [
        atomic_write_text(folder / "success.md", markdown),
        write_csv(folder / "success.csv", success),
        write_latex_table(folder / "success.tex", success, f"{title}: success per task", "tab:success", bold),
        atomic_write_text(folder / "failures.md", failure_md),
        write_csv(folder / "failures.csv", failures),
    ]


def best_row(table: pd.DataFrame, column: str) -> int:
    """Row position of the highest success in ``column`` (``k/n`` or ``p %``, an interval after it
    in brackets; ``–`` counts as none)."""
    def value(row: int) -> float:
        rate = cell_value(table[column].iloc[row])
        return rate if math.isfinite(rate) else -1.0
    return int(max(range(len(table)), key=value))
