"""``reports/lognet/``: the LoGNet evaluation table (with both baselines) and the training curves."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from collabot.lognet.training import EpochRecord
from collabot.report.markdown import write_csv, write_markdown_table

COLUMNS = {
    "samples": "test samples", "valid_pct": "valid %", "no_prediction": "no grasp",
    "valid_of_predicted_pct": "valid of grasps %",
    "translation_err_cm_median": "t err median [cm]", "approach_err_deg_median": "v err median [°]",
    "inplane_err_deg_median": "α err median [°]", "translation_err_cm_mean": "t err mean [cm]",
    "approach_err_deg_mean": "v err mean [°]", "inplane_err_deg_mean": "α err mean [°]",
    "no_contact_pct": "no contact %", "width_pct": "width %", "friction_cone_pct": "cone %",
    "collision_pct": "collision %",
}

FOOTER = """\
Test split: objects never seen in training (object-level 70/30 split). *valid %*: the predicted
pose, checked on the true mesh, closes both fingers on the object within the Robotiq 2F-85 stroke,
with the closing line inside the friction cone (μ = 0.5) at both contacts and no other contact
with the fingers, their closing sweeps or the palm (`collabot/grasping/validity.py`); the other
% columns give the first failed check. Errors are against the annotated grasp the sample was made
from, over samples with a prediction; α is compared modulo π (the gripper's symmetry).
*LoGNet (local crop)*: 2048 points of the crop ‖x − p‖∞ < r around the reference point (paper,
Eq. 3); with M > 1 hypotheses, the best-scored one. *LoGNet + closing step*: the same predictions
closed on the crop's own points at inference (`collabot/lognet/closing.py`: each finger stops at
the outermost crop point in its pad's path; the hypotheses are tried best score first and the
first whose closing line lies in both contacts' friction cones, with the open gripper free of
crop points, is kept; none: no grasp). *valid of grasps %*: valid among the samples that got a
grasp. *(a) whole view*: the same network trained and tested on the whole view downsampled to
2048 points and centred on p (a tabletop network handed a large object). *(b) analytic*: antipodal
pairs found on the crop's points with estimated normals, no learning (no grasp when the opposite
face is unseen)."""


def lognet_table(rows: Mapping[str, Mapping[str, float]]) -> pd.DataFrame:
    """One row per method, columns named for people."""
    frame = pd.DataFrame([{"method": method, **{COLUMNS[k]: row[k] for k in COLUMNS}} for method, row in rows.items()])
    return frame


def write_lognet_report(folder: Path, rows: Mapping[str, Mapping[str, float]],
                        training: Mapping[str, Sequence[EpochRecord]], budget: str) -> list[Path]:
    """``eval.md``, ``eval.csv`` and ``training.csv`` (per-epoch losses of every trained model)."""
    folder = Path(folder)
    table = lognet_table(rows)
    curves = pd.DataFrame([{"model": name, **dataclasses.asdict(record)}
                           for name, records in training.items() for record in records])
    winner = max(rows, key=lambda method: rows[method]["valid_pct"])
    summary = ", ".join(f"{method} {row['valid_pct']:.1f} %" for method, row in rows.items())
    footer = f"{FOOTER}\n\nValidity: {summary}; highest: {winner}.\n\nTraining budget: {budget}"
    return [
        write_csv(folder / "eval.csv", table),
        write_csv(folder / "training.csv", curves),
        write_markdown_table(folder / "eval.md", "LoGNet on the test split", table, footer, ".2f"),
    ]
