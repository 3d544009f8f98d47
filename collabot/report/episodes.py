"""``episodes.csv`` (one row per episode) and ``success.md`` (successes per task)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from collabot.report.markdown import write_csv, write_markdown_table
from collabot.result import EpisodeResult
from collabot.scene.options import TaskConfig


def episodes_frame(results: Sequence[EpisodeResult]) -> pd.DataFrame:
    """One row per episode with every scalar field of EpisodeResult."""
    return pd.DataFrame([r.as_row() for r in results])


def failure_counts(frame: pd.DataFrame) -> str:
    """The failed rows' categories with their counts, most frequent first (``slip_or_drop ×2, ...``), or ``–``."""
    failures = frame.loc[~frame["success"], "failure_category"].value_counts()
    return ", ".join(f"{k} ×{v}" for k, v in failures.items()) or "–"


def success_table(results: Sequence[EpisodeResult]) -> pd.DataFrame:
    """Task, robots, successes / episodes, success rate, mean wall time and the failure categories."""
    frame = episodes_frame(results)
    parts = {"time_capture_s", "time_segment_s", "time_fuse_s"}  # already inside time_perception_s
    time_columns = [c for c in frame.columns if c.startswith("time_") and c not in parts]
    frame["time_total_s"] = frame[time_columns].fillna(0.0).sum(axis=1)
    rows = []
    for task, group in frame.groupby("task", sort=False):
        rows.append({
            "task": task,
            "robots": int(group["num_robots"].iloc[0]),
            "success": f"{int(group['success'].sum())}/{len(group)}",
            "rate": float(group["success"].mean()),
            "mean time [s]": float(group["time_total_s"].mean()),
            "mean sim time [s]": float(group["sim_time_s"].mean()),
            "failures": failure_counts(group),
        })
    return pd.DataFrame(rows)


def perception_table(results: Sequence[EpisodeResult]) -> pd.DataFrame:
    """Per task and perception source: mean segmentation IoU and fused-cloud quality (camera runs)."""
    frame = episodes_frame(results)
    columns = {"segmentation_iou": "IoU", "cloud_accuracy_m": "accuracy [m]", "cloud_chamfer_m": "Chamfer [m]",
               "cloud_coverage": "coverage (1 cm)", "cloud_chamfer_visible_m": "Chamfer, seen [m]",
               "cloud_coverage_visible": "coverage, seen", "cloud_points": "points"}
    grouped = frame.groupby(["task", "perception_source"], sort=False)[list(columns)].mean()
    return grouped.rename(columns=columns).reset_index()


SUCCESS_FOOTER = ("Success = final pose within tolerance, never dropped or slipped, closed chain held, no harmful "
                  "contact, level while carried (checks and order: PROTOCOL.md). One row per episode: `episodes.csv`.")
PERCEPTION_FOOTER = ("IoU against the simulator's instance masks; accuracy = mean distance of the fused cloud to the "
                     "true surface, Chamfer = mean of accuracy and completeness, coverage = share of the true surface "
                     "within 1 cm of the cloud (the unseen underside counts as uncovered); the `seen` columns "
                     "measure completeness against the part of the true surface some camera saw (in its image and "
                     "not occluded), what fusion can recover. Empty for `mesh` perception.")


def write_episode_report(results: Sequence[EpisodeResult], folder: Path, title: str,
                         layout: str = "tasks", tasks: Sequence[TaskConfig] = ()) -> list[Path]:
    """Write ``episodes.csv``, the success table and ``perception.md`` into ``folder`` (atomically).

    ``layout="tasks"``: ``success.md`` is the per-task table. ``"table3"``: ``success.{md,csv,tex}``
    and ``failures.{md,csv}`` take the paper's layout and the per-task table moves to ``tasks.md``.
    ``"generalisation"``: ``generalisation.{md,csv,tex}`` and its summary as well, from ``tasks``
    (the experiment's task configs, which say each task's family, team size and obstacles).
    """
    folder = Path(folder)
    extra: list[Path] = []
    if layout == "table3":
        from collabot.report.table3 import write_table3

        extra = write_table3(results, folder, title)
    elif layout == "generalisation":
        from collabot.report.generalisation import write_generalisation

        extra = write_generalisation(results, tasks, folder, title)
    return [
        *extra,
        write_csv(folder / "episodes.csv", episodes_frame(results)),
        write_markdown_table(folder / ("tasks.md" if layout == "table3" else "success.md"),
                             f"{title}: success per task", success_table(results), SUCCESS_FOOTER, ".2f"),
        write_markdown_table(folder / "perception.md", f"{title}: perception", perception_table(results),
                        PERCEPTION_FOOTER, ".4f"),
    ]
