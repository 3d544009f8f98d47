"""Table I: ω, MSV and f_max of each selector's (and each VLM's) chosen grasps, per scene."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from collabot.grasping.scoring import ScoredSelection
from collabot.grasping.validity import OUTCOMES, CandidateCheck
from collabot.report.markdown import write_csv, write_markdown_table

# PROTOCOL.md, Table I: the paper's values (ω / MSV / f_max) for the side-by-side columns
PAPER_TABLE1 = {
    "TABLE-2": {"GPT-4.1": (0.31, 0.031, 16.5), "Gemini 2.5 Pro": (0.06, 0.030, 7.30)},
    "TABLE-3": {"GPT-4.1": (0.02, 2.767, 0.54), "Gemini 2.5 Pro": (0.02, 0.944, 0.48)},
    "Tilted TABLE": {"GPT-4.1": (0.03, 1.416, 1.63), "Gemini 2.5 Pro": (0.30, 2.693, 2.75)},
    "CHAIR": {"GPT-4.1": (0.10, 0.033, 1.08), "Gemini 2.5 Pro": (2.07, 0.043, 1.52)},
}


@dataclass(frozen=True)
class SceneSelections:
    """One scene's row material: its label, N, K, the object and every selector's scored choice
    (or the stage failure that left it without candidates)."""

    label: str
    num_robots: int
    num_candidates: int
    object_id: str
    object_mass_kg: float
    selections: tuple[ScoredSelection, ...]
    failure: str = ""
    candidate_checks: tuple[CandidateCheck, ...] = ()


def selections_frame(scenes: Sequence[SceneSelections]) -> pd.DataFrame:
    """Long format: one row per scene × selector."""
    rows = []
    for scene in scenes:
        for s in scene.selections:
            rows.append({"scene": scene.label, "selector": s.selector, "N": scene.num_robots,
                         "K": scene.num_candidates, "object": scene.object_id, "mass_kg": scene.object_mass_kg,
                         "labels": " ".join(map(str, s.labels)), "omega": s.omega, "msv": s.msv,
                         "f_max": s.f_max if s.feasible else math.nan, "status": s.status, "seconds": s.seconds})
        if not scene.selections:
            rows.append({"scene": scene.label, "selector": "", "N": scene.num_robots, "K": scene.num_candidates,
                         "object": scene.object_id, "mass_kg": scene.object_mass_kg, "labels": "",
                         "omega": math.nan, "msv": math.nan, "f_max": math.nan, "status": scene.failure,
                         "seconds": math.nan})
    return pd.DataFrame(rows)


def _cell(omega: float, msv: float, f_max: float, status: str) -> str:
    if status.startswith("vlm_error"):
        return "vlm_error"
    f_text = f"{f_max:.2f}" if math.isfinite(f_max) else "infeasible"
    return f"{omega:.2f} / {msv:.3f} / {f_text}"


def table1_frame(scenes: Sequence[SceneSelections], with_paper: bool = True) -> pd.DataFrame:
    """The paper's layout: a row per scene, a column ``ω / MSV / f_max`` per selector (then the paper's)."""
    rows = []
    for scene in scenes:
        row = {"scene": scene.label, "N / K": f"{scene.num_robots} / {scene.num_candidates}"}
        for s in scene.selections:
            row[s.selector] = _cell(s.omega, s.msv, s.f_max, s.status)
        if scene.failure:
            row["failure"] = scene.failure
        if with_paper:
            for model, values in PAPER_TABLE1.get(scene.label, {}).items():
                row[f"paper {model}"] = _cell(*values, "optimal")
        rows.append(row)
    return pd.DataFrame(rows).fillna("–")


def optimal_violations(scenes: Sequence[SceneSelections], reference: str = "optimal") -> list[str]:
    """Scenes where another selector's feasible f_max is below the reference's (should be none)."""
    problems = []
    for scene in scenes:
        best = next((s for s in scene.selections if s.selector == reference), None)
        if best is None:
            continue
        for s in scene.selections:
            if s.feasible and (not best.feasible or s.f_max < best.f_max - 1e-6 * max(1.0, best.f_max)):
                problems.append(f"{scene.label}: {s.selector} f_max {s.f_max:.4g} < {reference} {best.f_max:.4g}")
    return problems


def candidates_frame(scenes: Sequence[SceneSelections]) -> pd.DataFrame:
    """A row per scene, a column ``valid / proposed`` per candidate source (K is the row's)."""
    rows = []
    for scene in scenes:
        row = {"scene": scene.label, "N / K": f"{scene.num_robots} / {scene.num_candidates}"}
        for check in scene.candidate_checks:
            row[check.source] = check.failure or f"{check.valid} / {check.proposed}"
        rows.append(row)
    return pd.DataFrame(rows)


def candidate_outcomes_frame(scenes: Sequence[SceneSelections]) -> pd.DataFrame:
    """Long format: one row per scene × source, a column per first failing check."""
    return pd.DataFrame([{"scene": scene.label, "source": check.source, "K": check.requested,
                          "proposed": check.proposed, **{name: check.outcomes.get(name, 0) for name in OUTCOMES},
                          "failure": check.failure}
                         for scene in scenes for check in scene.candidate_checks])


def candidates_footer(outcomes_csv: str) -> str:
    """What the candidate table's cells mean; ``outcomes_csv``: where its long format lies."""
    return (
        "Each cell: the candidates of that source that would hold the object's true mesh / the candidates it "
        "proposed, from the robots' camera cloud (K asked for). Checked as `collabot/grasping/validity.py` does: "
        "both fingers meet the surface, the width fits the stroke, the closing line lies in the friction cone at "
        "both contacts, and the re-centred gripper holds no other point. `lognet` is the packaged checkpoint unless "
        f"`stages.grasping.checkpoint` names one. First failing check per candidate: `{outcomes_csv}`.")


def write_table1(scenes: Sequence[SceneSelections], folder: Path, title: str, vlm_used: bool) -> list[Path]:
    """``table1.md`` (paper layout, with the check on ``optimal``) and ``selections.csv`` (long format)."""
    folder = Path(folder)
    problems = optimal_violations(scenes)
    check = ("Check: `optimal` has the lowest f_max in every scene." if not problems else
             "CHECK FAILED: " + "; ".join(problems))
    vlm_note = "" if vlm_used else " No VLM was used in this run: every column is a model-free selector."
    footer = (
        "Each cell is ω / MSV / f_max of the chosen grasp set (collabot/grasping/metrics.py): ω = ‖G e‖ with e "
        "the stacked unit inward normals (relaxed force closure, lower is better), MSV = σ_min(G) (higher is "
        "better), f_max = the largest contact force of min fᵀf s.t. G f + w_g = 0 in the friction cones, over the "
        "object's weight (lower is better). "
        "Metrics use the object's true mass and centre of mass; selectors see the perceived centre of mass, except "
        f"`optimal` (every N-subset, lowest f_max: the ceiling on that metric). {check}{vlm_note} "
        "`paper …` columns: the paper's Table I (PROTOCOL.md), different objects and robots. "
        "Long format with labels and times: `selections.csv`.")
    files = [
        write_markdown_table(folder / "table1.md", f"{title}: grasp selection (Table I)", table1_frame(scenes),
                             footer, floatfmt=".3f"),
        write_csv(folder / "selections.csv", selections_frame(scenes)),
    ]
    if any(scene.candidate_checks for scene in scenes):
        files += [write_markdown_table(folder / "candidates.md", f"{title}: physically valid candidates",
                                       candidates_frame(scenes), candidates_footer("candidates.csv"),
                                       floatfmt=".0f"),
                  write_csv(folder / "candidates.csv", candidate_outcomes_frame(scenes))]
    return files
