"""``episodes.csv`` (one row per episode) and ``success.md`` (successes per task)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from collabot.artifacts import atomic_write_text
from collabot.result import EpisodeResult


def episodes_frame(results: Sequence[EpisodeResult]) -> pd.DataFrame:
    """One row per episode with every scalar field of EpisodeResult."""
    return pd.DataFrame([r.as_row() for r in results])


def success_table(results: Sequence[EpisodeResult]) -> pd.DataFrame:
    """Task, robots, successes / episodes, success rate, mean wall time and the failure categories."""
    frame = episodes_frame(results)
    time_columns = [c for c in frame.columns if c.startswith("time_")]
    frame["time_total_s"] = frame[time_columns].fillna(0.0).sum(axis=1)
    rows = []
    for task, group in frame.groupby("task", sort=False):
        failures = group.loc[~group["success"], "failure_category"].value_counts()
        rows.append({
            "task": task,
            "robots": int(group["num_robots"].iloc[0]),
            "success": f"{int(group['success'].sum())}/{len(group)}",
            "rate": float(group["success"].mean()),
            "mean time [s]": float(group["time_total_s"].mean()),
            "mean sim time [s]": float(group["sim_time_s"].mean()),
            "failures": ", ".join(f"{k} ×{v}" for k, v in failures.items()) or "–",
        })
    return pd.DataFrame(rows)


def write_episode_report(results: Sequence[EpisodeResult], folder: Path, title: str) -> tuple[Path, Path]:
    """Write ``episodes.csv`` and ``success.md`` into ``folder`` (atomically) and return their paths."""
    folder = Path(folder)
    buffer = io.StringIO()
    episodes_frame(results).to_csv(buffer, index=False)
    csv_path = atomic_write_text(folder / "episodes.csv", buffer.getvalue())
    table = success_table(results).to_markdown(index=False, floatfmt=".2f")
    text = (f"# {title}: success per task\n\n{table}\n\n"
            "Success = final pose within tolerance, never dropped or slipped, closed chain held, no harmful "
            "contact, level while carried (checks and order: PROTOCOL.md). One row per episode: "
            "`episodes.csv`.\n")
    md_path = atomic_write_text(folder / "success.md", text)
    return csv_path, md_path
