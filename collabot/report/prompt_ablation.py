"""Table II: the prompt ablation, f_max mean ± std over the views and the success count."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from collabot.grasping.scoring import ScoredSelection
from collabot.pipeline.ik_check import IKCheck
from collabot.report.markdown import write_csv, write_markdown_table

# PROTOCOL.md, Table II: (mean, std, successes) per variant for Gemini 2.5 Pro and GPT-4.1
PAPER_TABLE2 = {
    "w/o ABC": {"Gemini 2.5 Pro": (5.40, 3.79, 2), "GPT-4.1": (26.06, 33.01, 2)},
    "w/o BC": {"Gemini 2.5 Pro": (20.36, 25.15, 3), "GPT-4.1": (32.94, 23.27, 2)},
    "w/o B": {"Gemini 2.5 Pro": (20.36, 25.15, 3), "GPT-4.1": (31.83, 24.84, 2)},
    "w/o C": {"Gemini 2.5 Pro": (4.71, 1.96, 3), "GPT-4.1": (26.72, 19.67, 3)},
    "full": {"Gemini 2.5 Pro": (4.57, 2.20, 3), "GPT-4.1": (23.71, 22.95, 3)},
}


@dataclass(frozen=True)
class ViewOutcome:
    """One view's answer for one (model or selector, prompt variant): its score and IK check."""

    view: str
    answerer: str
    variant: str
    scored: ScoredSelection
    ik: IKCheck

    @property
    def success(self) -> bool:
        return self.scored.feasible and self.ik.feasible


def outcomes_frame(outcomes: Sequence[ViewOutcome]) -> pd.DataFrame:
    """Long format: one row per view × answerer × variant."""
    return pd.DataFrame([{
        "view": o.view, "answerer": o.answerer, "variant": o.variant, "labels": " ".join(map(str, o.scored.labels)),
        "f_max": o.scored.f_max if o.scored.feasible else math.nan, "status": o.scored.status,
        "ik_feasible": o.ik.feasible, "ik_reason": o.ik.reason, "success": o.success,
    } for o in outcomes])


def _summary(values: list[float], successes: int, views: int) -> str:
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return f"– ({successes}/{views})"
    return f"{np.mean(finite):.2f} ± {np.std(finite):.2f} ({successes}/{views})"


def table2_frame(outcomes: Sequence[ViewOutcome], vlm_used: bool = True) -> pd.DataFrame:
    """A row per prompt variant, a column per model: f_max mean ± std (successes/views); without a
    VLM, a row per model-free selector and one column."""
    frame = outcomes_frame(outcomes)
    if not vlm_used:
        return pd.DataFrame([{"selector": name, "f_max (successes)": _summary(
            list(group["f_max"]), int(group["success"].sum()), len(group))}
            for name, group in frame.groupby("answerer", sort=False)])
    rows = []
    for variant, group in frame.groupby("variant", sort=False):
        row = {"prompt": variant}
        for answerer, cell in group.groupby("answerer", sort=False):
            row[answerer] = _summary(list(cell["f_max"]), int(cell["success"].sum()), len(cell))
        for model, (mean, std, count) in PAPER_TABLE2.get(variant, {}).items():
            row[f"paper {model}"] = f"{mean:.2f} ± {std:.2f} ({count}/3)"
        rows.append(row)
    return pd.DataFrame(rows).fillna("–")


def write_table2(outcomes: Sequence[ViewOutcome], folder: Path, title: str, vlm_used: bool) -> list[Path]:
    """``table2.md`` and ``ablation.csv`` (long format)."""
    folder = Path(folder)
    note = ("" if vlm_used else " No VLM was used in this run (no provider configured): the rows are the "
            "model-free selectors, to which prompt variants do not apply.")
    footer = ("f_max (largest contact force over the object's weight, true mass and centre of mass) of the chosen "
              "grasp set: mean ± std over the views where its problem is feasible; in brackets the successes, a "
              "selection succeeding when its f_max problem is feasible and the grasp set is IK-feasible for the N "
              f"robots.{note} The paper's Table II for comparison: PROTOCOL.md (`paper …` columns when a VLM ran). "
              "Per view: `ablation.csv`.")
    return [
        write_markdown_table(folder / "table2.md", f"{title}: prompt ablation (Table II)",
                             table2_frame(outcomes, vlm_used), footer, floatfmt=".2f"),
        write_csv(folder / "ablation.csv", outcomes_frame(outcomes)),
    ]
