"""The generalisation benchmark's tables: success by family × team size × obstacle placement.

A task of the benchmark is one (family, N, obstacles) cell; what the cell is comes from the task's
config, not from the task's name: the object's family (``table`` for the episode table), the
number of robots, and where its path obstacles stand (``start``, ``path`` or ``goal`` by their
``along``). Every rate carries its 95 % Wilson interval: cells hold a handful of episodes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from collabot.artifacts import atomic_write_text
from collabot.report.episodes import episodes_frame, failure_counts
from collabot.report.latex import write_latex_table
from collabot.report.markdown import write_csv, write_markdown_table
from collabot.report.statistics import wilson_interval
from collabot.result import EpisodeResult
from collabot.scene.options import TaskConfig

START_ALONG, GOAL_ALONG = 0.25, 0.75  # an obstacle before / after these shares of the path is at the start / goal


def obstacle_placement(task: TaskConfig) -> str:
    """``none``, or where the task's obstacles stand (``start``, ``path``, ``goal``; several joined by +)."""
    places = ["start" if o.along <= START_ALONG else "goal" if o.along >= GOAL_ALONG else "path"
              for o in task.obstacles]
    return "+".join(sorted(set(places), key=["start", "path", "goal"].index)) or "none"


def cell_frame(results: Sequence[EpisodeResult], tasks: Sequence[TaskConfig]) -> pd.DataFrame:
    """Every episode row with its cell: ``family``, ``robots`` and ``obstacles`` from its task's config."""
    cells = {t.name: (t.object.family, t.num_robots, obstacle_placement(t)) for t in tasks}
    frame = episodes_frame(results)
    unknown = sorted(set(frame["task"]) - set(cells))
    if unknown:
        raise ValueError(f"results of tasks the config does not hold: {', '.join(unknown)}")
    frame[["family", "robots", "obstacles"]] = [cells[name] for name in frame["task"]]
    return frame


def _rates(frame: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    rows = []
    for key, group in frame.groupby(keys, sort=True):
        rate = wilson_interval(int(group["success"].sum()), len(group))
        rows.append({**dict(zip(keys, key, strict=True)),  # a list of keys groups by tuples
                     "success": rate.count_text(), "rate": rate.value, "failures": failure_counts(group)})
    return pd.DataFrame(rows)


def generalisation_tables(results: Sequence[EpisodeResult], tasks: Sequence[TaskConfig]) -> dict[str, pd.DataFrame]:
    """``cells`` (family × N × obstacles), ``families``, ``robots``, ``obstacles`` and ``overall``."""
    frame = cell_frame(results, tasks)
    frame["all"] = "all episodes"
    return {"cells": _rates(frame, ["family", "robots", "obstacles"]), "families": _rates(frame, ["family"]),
            "robots": _rates(frame, ["robots"]), "obstacles": _rates(frame, ["obstacles"]),
            "overall": _rates(frame, ["all"])}


FOOTER = ("Success k/n [95 % Wilson interval, %]; rate = k/n. A cell is one task of the benchmark: the object's "
          "family (table = the episode table), the team size N and where its box obstacles stand on the path "
          "(start: the first quarter, goal: the last, else path). Failure categories in PROTOCOL.md's order of "
          "checks; failed episodes have their sheet under episodes/. One row per episode: `episodes.csv`.")


def write_generalisation(results: Sequence[EpisodeResult], tasks: Sequence[TaskConfig], folder: Path,
                         title: str) -> list[Path]:
    """``generalisation.{md,csv,tex}`` (the cells) and ``generalisation_summary.md`` (by family, N, obstacles)."""
    tables = generalisation_tables(results, tasks)
    summary = "\n\n".join(
        f"## By {name}\n\n{tables[name].to_markdown(index=False, floatfmt='.2f')}"
        for name in ("overall", "families", "robots", "obstacles"))
    heading = f"{title}: success by family, team size and obstacles"
    return [
        write_markdown_table(folder / "generalisation.md", heading, tables["cells"], FOOTER, ".2f"),
        write_csv(folder / "generalisation.csv", tables["cells"]),
        write_latex_table(folder / "generalisation.tex", tables["cells"], heading, "tab:generalisation"),
        atomic_write_text(folder / "generalisation_summary.md", f"# {title}: summary\n\n{summary}\n\n{FOOTER}\n"),
    ]
