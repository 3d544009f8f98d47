"""Plots of the paper report, for the comparisons people would rather see than read: success per
task against the paper's, where an episode's time goes, f_max per selector and scene, and the
LoGNet training curves. Matplotlib's Agg backend: no display is needed."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from collabot.artifacts import atomic_path
from collabot.report.paper import TIMING_COLUMNS
from collabot.report.table3 import PAPER_EPISODES, PAPER_TASKS


def save_figure(figure: plt.Figure, path: Path, dpi: int = 120) -> Path:
    """Lay out, write atomically as PNG and close ``figure``."""
    figure.tight_layout()
    with atomic_path(path) as target:
        figure.savefig(target, dpi=dpi, format="png")
    plt.close(figure)
    return path


def plot_success(episodes: pd.DataFrame, path: Path) -> Path:
    """Bars: our success rate per task beside the paper's CollaBot (Table III)."""
    tasks = list(dict.fromkeys(episodes["task"]))
    ours = [episodes.loc[episodes["task"] == t, "success"].mean() for t in tasks]
    paper = [PAPER_TASKS[t][1] / PAPER_EPISODES if t in PAPER_TASKS else math.nan for t in tasks]
    labels = [PAPER_TASKS[t][0] if t in PAPER_TASKS else t for t in tasks]
    x = np.arange(len(tasks))
    figure, ax = plt.subplots(figsize=(1.4 * len(tasks) + 2, 3.2))
    ax.bar(x - 0.2, ours, 0.4, label="ours")
    ax.bar(x + 0.2, paper, 0.4, label="paper", color="0.7")
    counts = episodes.groupby("task", sort=False)["success"].agg(["sum", "count"])
    for i, task in enumerate(tasks):
        ax.text(x[i] - 0.2, ours[i] + 0.02, f"{int(counts.loc[task, 'sum'])}/{int(counts.loc[task, 'count'])}",
                ha="center", fontsize=8)
    ax.set_xticks(x, labels)
    ax.set_ylim(0, 1.1)
    ax.set_ylabel("success rate")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    return save_figure(figure, path)


def plot_timings(timings: pd.DataFrame, path: Path) -> Path:
    """Stacked horizontal bars: mean seconds per timing column, one bar per row of ``timing_table``."""
    figure, ax = plt.subplots(figsize=(7, 0.45 * len(timings) + 1.6))
    left = np.zeros(len(timings))
    for column in TIMING_COLUMNS:
        values = np.nan_to_num(timings[column].to_numpy(dtype=float))
        ax.barh(np.arange(len(timings)), values, left=left, label=column)
        left += values
    ax.set_yticks(np.arange(len(timings)), timings["task"])
    ax.invert_yaxis()
    ax.set_xlabel("mean time per episode [s]")
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.25 if len(timings) < 5 else -0.12))
    return save_figure(figure, path)


def plot_f_max(selections: pd.DataFrame, path: Path) -> Path:
    """Grouped bars (log scale): f_max of every selector's grasp set per Table I scene; infeasible omitted."""
    scenes = list(dict.fromkeys(selections["scene"]))
    selectors = [s for s in dict.fromkeys(selections["selector"]) if s]
    width = 0.8 / max(1, len(selectors))
    figure, ax = plt.subplots(figsize=(1.6 * len(scenes) + 2, 3.2))
    for k, selector in enumerate(selectors):
        rows = selections[selections["selector"] == selector].set_index("scene")
        values = [float(rows.loc[s, "f_max"]) if s in rows.index else math.nan for s in scenes]
        ax.bar(np.arange(len(scenes)) + (k - (len(selectors) - 1) / 2) * width, values, width, label=selector)
    ax.set_xticks(np.arange(len(scenes)), scenes)
    ax.set_yscale("log")
    ax.set_ylabel("f_max / weight (lower is better)")
    ax.legend(fontsize=8)
    return save_figure(figure, path)


def plot_training(curves: pd.DataFrame, path: Path) -> Path:
    """Train and test loss per epoch of every trained LoGNet model."""
    figure, ax = plt.subplots(figsize=(5.5, 3.2))
    for model, group in curves.groupby("model", sort=False):
        line, = ax.plot(group["epoch"], group["train_loss"], label=f"{model} train")
        ax.plot(group["epoch"], group["test_loss"], "--", color=line.get_color(), label=f"{model} test")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss (Eq. 4)")
    ax.legend(fontsize=7)
    return save_figure(figure, path)
