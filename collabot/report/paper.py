"""``reports/<paper>/``: every table of the paper in Markdown, CSV and LaTeX, and an index.

Each section's flow has already written its own report in a subfolder (``table1/``, ``table2/``,
``table3/``, ``lognet/``) with its long-format CSVs; this module puts the tables side by side at
the top of the folder in the three formats people paste from, with the best cell of a column (or
of a row, for Table I's per-scene comparison) in bold as the paper does.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from collabot.artifacts import atomic_write_text
from collabot.report.latex import write_latex_table
from collabot.report.markdown import write_csv
from collabot.result import EpisodeResult

# The paper's breakdown (PROTOCOL.md, "Component timings"; its alignment task) and which of our
# stages each column adds up. Perception and the simulated rollout have no paper figure.
TIMING_COLUMNS = {
    "perception": ("perception",),
    "VLM / selection": ("selection",),
    "local grasp": ("candidates",),
    "collaborative grasp": ("refine", "ik"),
    "stage 1": ("model", "stage1"),
    "stage 2": ("stage2",),
    "rollout": ("rollout",),
}
PAPER_TIMINGS = {"VLM / selection": 25.9, "local grasp": 96.3, "collaborative grasp": 21.1, "stage 1": 6.6,
                 "stage 2": 28.0}
TIMING_FOOTER = ("Mean wall time per episode [s] over the episodes where the stage ran, on this run's machine "
                 "(`provenance.json`). *VLM / selection*: the selector's answer (a VLM's inference when one is "
                 "configured); *collaborative grasp*: refinement and the multi-robot IK check; *stage 1* includes "
                 "building the MuJoCo model the planner checks collisions on; *stage 2* includes the closed-chain "
                 "tracking and time parameterisation. The paper's row is its alignment task (PROTOCOL.md); "
                 "per-episode times are the `time_*_s` columns of `table3/episodes.csv`.")


@dataclass(frozen=True)
class PaperTable:
    """One table of the report: its file stem, title, frame, note and the cells to set in bold."""

    key: str
    title: str
    frame: pd.DataFrame
    footer: str
    bold: tuple[tuple[int, str], ...] = ()


def timing_table(results: Sequence[EpisodeResult]) -> pd.DataFrame:
    """A row per task (then all episodes, then the paper's): mean seconds per timing column."""
    groups: dict[str, list[EpisodeResult]] = {}
    for result in results:
        groups.setdefault(result.task, []).append(result)
    rows = [{"task": task, "episodes": len(episodes), **mean_stage_times(episodes)}
            for task, episodes in groups.items()]
    rows.append({"task": "all", "episodes": len(results), **mean_stage_times(results)})
    rows.append({"task": "paper (Align)", "episodes": "–",
                 **{column: PAPER_TIMINGS.get(column, math.nan) for column in TIMING_COLUMNS}})
    return pd.DataFrame(rows, columns=["task", "episodes", *TIMING_COLUMNS])


def mean_stage_times(episodes: Sequence[EpisodeResult],
                     columns: Mapping[str, Sequence[str]] = TIMING_COLUMNS) -> dict[str, float]:
    """Per column, the mean over episodes of the sum of its stages' wall times (an episode counts
    when one of them ran)."""
    means = {}
    for column, stages in columns.items():
        totals = [sum(r.timings[s] for s in stages if math.isfinite(r.timings.get(s, math.nan))) for r in episodes
                  if any(math.isfinite(r.timings.get(s, math.nan)) for s in stages)]
        means[column] = float(np.mean(totals)) if totals else math.nan
    return means


def cell_value(cell: object) -> float:
    """The number a cell stands for: ``k/n`` as a rate, ``p %``, ``a / b / f`` (Table I) as its f_max,
    ``m ± s (k/n)`` as its mean (an interval after a rate, ``[lo, hi]``, is left aside); NaN for text."""
    text = re.sub(r"\s*\[[^\]]*\]$", "", str(cell).strip())
    if re.fullmatch(r"\d+/\d+", text):
        k, n = text.split("/")
        return float(k) / float(n) if float(n) else math.nan
    if text.endswith("%"):
        return _number(text.rstrip(" %")) / 100
    if text.count(" / ") == 2:
        return _number(text.split(" / ")[2])
    return _number(text.split(" ± ")[0])


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def best_in_columns(frame: pd.DataFrame, columns: Sequence[str], higher: bool) -> tuple[tuple[int, str], ...]:
    """(row, column) of the best value of every column of ``columns`` (ties all bold; NaN never)."""
    return tuple(cell for column in columns for cell in _best(frame, [(r, column) for r in range(len(frame))], higher))


def best_in_rows(frame: pd.DataFrame, columns: Sequence[str], higher: bool) -> tuple[tuple[int, str], ...]:
    """(row, column) of the best value among ``columns`` in every row."""
    return tuple(cell for r in range(len(frame)) for cell in _best(frame, [(r, c) for c in columns], higher))


def _best(frame: pd.DataFrame, cells: list[tuple[int, str]], higher: bool) -> list[tuple[int, str]]:
    values = {(r, c): cell_value(frame[c].iloc[r]) for r, c in cells}
    finite = [v for v in values.values() if math.isfinite(v)]
    if not finite:
        return []
    target = max(finite) if higher else min(finite)
    return [cell for cell, v in values.items() if math.isfinite(v) and math.isclose(v, target, rel_tol=1e-9)]


def write_paper_tables(tables: Sequence[PaperTable], folder: Path, title: str, preamble: str) -> list[Path]:
    """``<key>.md``, ``<key>.csv`` and ``<key>.tex`` of every table and ``index.md`` with all of them."""
    folder = Path(folder)
    files, sections = [], [f"# {title}\n\n{preamble}\n"]
    for table in tables:
        markdown = _formatted(table.frame).to_markdown(index=False)
        text = f"## {table.title}\n\n{markdown}\n\n{table.footer}\n"
        sections.append(text)
        files += [
            atomic_write_text(folder / f"{table.key}.md", text[1:]),  # its own file: a top-level heading
            write_csv(folder / f"{table.key}.csv", table.frame),
            write_latex_table(folder / f"{table.key}.tex", _formatted(table.frame), table.title,
                              f"tab:{table.key}", table.bold),
        ]
    files.append(atomic_write_text(folder / "index.md", "\n".join(sections)))
    return files


def _formatted(frame: pd.DataFrame) -> pd.DataFrame:
    """Floats with two decimals and NaN as an en dash (in every format but the CSV)."""
    def text(value: object) -> object:
        if isinstance(value, float):
            return "–" if math.isnan(value) else f"{value:.2f}"
        return value
    return frame.map(text)
