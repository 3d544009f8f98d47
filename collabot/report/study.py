"""A study's report: every row (the base, then each variant) per task, with intervals and tests.

Rates come with their 95 % Wilson interval. Rows of an ablation or a robustness study ran on the
base's episodes, so each is compared with the base episode by episode (the paired difference and
the exact McNemar p-value); a team-size study changes the task, so its rows stand alone and add
what changes with N: each robot's share of the lift, f_max and the squeeze. Markdown, CSV,
LaTeX (booktabs) and plots of the rates with their intervals.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from collabot.artifacts import atomic_write_text
from collabot.report.episodes import episodes_frame, failure_counts
from collabot.report.latex import write_latex_table
from collabot.report.markdown import write_csv
from collabot.report.paper import mean_stage_times
from collabot.report.paper_plots import save_figure
from collabot.report.statistics import paired_comparison, wilson_interval
from collabot.result import EpisodeResult
from collabot.study_options import StudyConfig

# the study's stage-time columns and the EpisodeResult timings each adds up
STAGE_TIMES = {"perception [s]": ("perception",), "grasps [s]": ("candidates", "selection", "refine"),
               "planning [s]": ("model", "ik", "stage1", "stage2"), "rollout [s]": ("rollout",)}


def study_frame(config: StudyConfig, rows: Sequence[tuple[str, Sequence[EpisodeResult]]]) -> pd.DataFrame:
    """One numeric row per (row, task) and per row over all its tasks ("all")."""
    factors = {config.base_name: ("", math.nan), **{v.name: (v.factor, v.level) for v in config.variants}}
    base = {(r.task, r.episode): r.success for r in rows[0][1]}
    records = []
    for name, results in rows:
        by_task: dict[str, list[EpisodeResult]] = {}
        for result in results:
            by_task.setdefault(result.task, []).append(result)
        groups = list(by_task.items()) + ([("all", list(results))] if len(by_task) > 1 else [])
        for task, group in groups:
            records.append({"variant": name, "factor": factors[name][0], "level": factors[name][1], "task": task,
                            **_group_figures(group, base, config.kind != "scaling")})
    return pd.DataFrame(records)


def _group_figures(group: Sequence[EpisodeResult], base: dict[tuple[str, int], bool], paired: bool) -> dict:
    frame = episodes_frame(group)
    rate = wilson_interval(int(frame["success"].sum()), len(frame))
    figures = {"robots": int(frame["num_robots"].iloc[0]), "episodes": rate.trials, "successes": rate.successes,
               "rate": rate.value, "ci_low": rate.low, "ci_high": rate.high}
    if paired:  # over the episodes both ran: this group's
        comparison = paired_comparison(base, {(r.task, r.episode): r.success for r in group})
        figures.update(difference=comparison.difference, only_base=comparison.only_base,
                       only_variant=comparison.only_variant, mcnemar_p=comparison.p_value)
    figures["failures"] = failure_counts(frame)
    figures.update(mean_stage_times(group, STAGE_TIMES))
    # pandas skips NaN (episodes never carried, infeasible metrics): NaN only when none has a value
    figures.update(load_share_max=float(frame["load_share_max"].mean()), f_max=float(frame["grasp_f_max"].median()),
                   grip_force_n=float(frame["grip_force_n"].mean()),
                   interaction_force_n=float(frame["interaction_force_median_n"].median()),
                   interaction_torque_nm=float(frame["interaction_torque_median_nm"].median()),
                   slip_mm=1000 * float(frame["max_slip_m"].median()))
    return figures


def display_frame(kind: str, frame: pd.DataFrame) -> pd.DataFrame:
    """The table people read: the rate with its interval, the paired test, failures, stage times."""
    rows = []
    for _, row in frame.iterrows():
        rate = wilson_interval(int(row["successes"]), int(row["episodes"]))
        cells = {"variant": row["variant"], "task": row["task"]}
        if kind == "robustness":
            cells = {"factor": row["factor"] or "nominal", "level": _level(row["level"]), **cells}
        if kind == "scaling":
            cells["N"] = int(row["robots"])
        cells["success [95 % CI]"] = rate.text()
        if kind != "scaling":
            base_row = row["variant"] == frame["variant"].iloc[0]
            cells["Δ vs base"] = "–" if base_row else f"{100 * row['difference']:+.0f} pp"
            discordant = f"({int(row['only_base'])}/{int(row['only_variant'])})" if not base_row else ""
            cells["McNemar p"] = "–" if base_row else f"{row['mcnemar_p']:.3f} {discordant}"
            cells["interaction F [N] · τ [N·m]"] = (f"{_number(row['interaction_force_n'])} · "
                                                    f"{_number(row['interaction_torque_nm'])}")
            cells["slip [mm]"] = _number(row["slip_mm"])
        else:
            cells["max load share (1/N)"] = (f"{row['load_share_max']:.2f} ({1 / row['robots']:.2f})"
                                            if math.isfinite(row["load_share_max"]) else "–")
            cells["f_max [× weight]"] = _number(row["f_max"])
            cells["squeeze [N]"] = _number(row["grip_force_n"])
        cells["failures"] = row["failures"]
        cells.update({column: _number(row[column]) for column in STAGE_TIMES})
        rows.append(cells)
    return pd.DataFrame(rows)


def _level(level: float) -> str:
    return "–" if not math.isfinite(level) else f"{level:g}"


def _number(value: float) -> str:
    return f"{value:.2f}" if math.isfinite(value) else "–"


FOOTERS = {
    "ablation": ("Every variant ran on the base's episodes (the same seeds, object instances and placements). "
                 "*success*: successes/episodes, the rate and its 95 % Wilson interval. *Δ vs base*: the paired "
                 "difference in percentage points; *McNemar p*: the exact two-sided McNemar test on the episodes "
                 "where the two disagree (in brackets: solved by the base only / by the variant only). "
                 "*interaction*: median over the carried episodes of each carry's median interaction force and "
                 "torque (the part of the grippers' wrenches on the object in the grasp matrix's null space, "
                 "largest robot); *slip*: median of the episodes' largest gripper slip. Stage times "
                 "are the mean wall seconds per episode where the stage ran."),
    "robustness": ("Each level changes one factor from the nominal base and runs the base's episodes. Physical "
                   "factors (friction, mass, centre of mass) change the simulated object only: perception, "
                   "grasping and planning keep the nominal model. Sensor factors change what the cameras report. "
                   "*success*: the rate and its 95 % Wilson interval; *Δ vs base* and *McNemar p*: paired with the "
                   "base's episodes (exact two-sided test; in brackets base-only / level-only successes)."),
    "scaling": ("One row per team size N on objects sized for it (the seeds are shared; the tasks are not, so "
                "rows are not paired). *max load share*: the most-loaded robot's share of the grippers' upward "
                "force while carried, mean over the row's carried episodes (1/N is an even split); *f_max*: "
                "median of the executed grasps' f_max (the largest contact force the SOCP needs, per object "
                "weight); *squeeze*: mean push of one finger while carried."),
}


def write_study_report(config: StudyConfig, rows: Sequence[tuple[str, Sequence[EpisodeResult]]],
                       numbers: pd.DataFrame, folder: Path) -> list[Path]:
    """``study.{md,csv,tex}`` from ``numbers`` (``study_frame``), ``episodes.csv`` (every row's
    episodes, with a ``variant`` column) and ``rates.png`` (and, for a team-size study, ``scaling.png``)."""
    folder = Path(folder)
    table = display_frame(config.kind, numbers)
    title = f"{config.name}: {config.kind} study"
    base = config.experiment
    episodes = sum(t.episodes for t in base.tasks)
    preamble = (f"Base experiment: {len(base.tasks)} task(s) ({', '.join(t.task.name for t in base.tasks)}), "
                f"{episodes} episode(s) per row, seed {base.seed}; {len(config.variants)} variant(s). Overrides "
                "per variant below; each variant's own episode report is under `runs/<variant>/`.")
    overrides = "\n".join(f"- **{v.name}**: " + (", ".join(f"`{o}`" for o in v.overrides) or "no overrides")
                          for v in config.variants)
    markdown = table.to_markdown(index=False)
    plots = [plot_rates(config.kind, numbers, folder / "rates.png", config.nominal)]
    if config.kind == "scaling":
        plots.append(plot_scaling(numbers, folder / "scaling.png"))
    images = "\n".join(f"![{p.stem}]({p.name})" for p in plots)
    text = (f"# {title}\n\n{preamble}\n\n## Results\n\n{markdown}\n\n{FOOTERS[config.kind]}\n\n{images}\n\n"
            f"## Variants\n\n- **{config.base_name}** (base): no overrides\n{overrides}\n")
    long = pd.concat([episodes_frame(results).assign(variant=name) for name, results in rows], ignore_index=True)
    return [
        atomic_write_text(folder / "study.md", text),
        write_csv(folder / "study.csv", numbers),
        write_latex_table(folder / "study.tex", table, title, f"tab:{config.name}"),
        write_csv(folder / "episodes.csv", long),
        *plots,
    ]


def _error_bars(rows: pd.DataFrame) -> np.ndarray:
    return np.vstack([rows["rate"] - rows["ci_low"], rows["ci_high"] - rows["rate"]]).clip(min=0)


def plot_rates(kind: str, frame: pd.DataFrame, path: Path, nominal: Mapping[str, float] | None = None) -> Path:
    """Success rates with their 95 % intervals: one curve per factor over its levels (robustness,
    the base at its ``nominal`` level of the factor), success against N (scaling), or one bar per
    variant (ablation)."""
    overall = frame.loc[frame["task"] == "all"] if (frame["task"] == "all").any() else frame
    if kind == "robustness":
        factors = [f for f in dict.fromkeys(overall["factor"]) if f]
        figure, axes = plt.subplots(1, max(len(factors), 1), figsize=(3.2 * max(len(factors), 1), 3.0),
                                    squeeze=False, sharey=True)
        base = overall.iloc[[0]]
        for ax, factor in zip(axes[0], factors, strict=False):
            rows = overall.loc[overall["factor"] == factor]
            if nominal and factor in nominal:
                rows = pd.concat([rows, base.assign(level=nominal[factor])]).sort_values("level")
            ax.errorbar(rows["level"], rows["rate"], yerr=_error_bars(rows), marker="o", capsize=3)
            ax.set_title(factor)
            ax.set_xlabel("level")
            ax.set_ylim(-0.05, 1.05)
        axes[0][0].set_ylabel("success (95 % CI)")
    elif kind == "scaling":
        figure, ax = plt.subplots(figsize=(4.5, 3.0))
        ax.errorbar(overall["robots"], overall["rate"], yerr=_error_bars(overall), marker="o", capsize=3)
        ax.set_xlabel("robots N")
        ax.set_ylabel("success (95 % CI)")
        ax.set_ylim(-0.05, 1.05)
    else:
        figure, ax = plt.subplots(figsize=(5.5, 0.45 * len(overall) + 1.2))
        y = np.arange(len(overall))[::-1]
        ax.errorbar(overall["rate"], y, xerr=_error_bars(overall), fmt="o", capsize=3)
        ax.set_yticks(y, overall["variant"])
        ax.set_xlim(-0.05, 1.05)
        ax.set_xlabel("success (95 % CI)")
    return save_figure(figure, path, dpi=110)


def plot_scaling(frame: pd.DataFrame, path: Path) -> Path:
    """Against N: the most-loaded robot's share (and 1/N), f_max, and where an episode's time goes."""
    rows = frame.loc[frame["task"] != "all"].groupby("robots").mean(numeric_only=True).reset_index()
    figure, axes = plt.subplots(1, 3, figsize=(11, 3.0))
    axes[0].plot(rows["robots"], rows["load_share_max"], "o-", label="most-loaded robot")
    axes[0].plot(rows["robots"], 1 / rows["robots"], "k--", label="even split 1/N")
    axes[0].set_ylabel("share of the lift")
    axes[0].legend(fontsize=8)
    axes[1].plot(rows["robots"], rows["f_max"], "o-")
    axes[1].set_ylabel("f_max [× weight] (median)")
    bottom = np.zeros(len(rows))
    for column in STAGE_TIMES:
        values = rows[column].fillna(0.0).to_numpy()
        axes[2].bar(rows["robots"], values, bottom=bottom, label=column.removesuffix(" [s]"))
        bottom += values
    axes[2].set_ylabel("wall time per episode [s]")
    axes[2].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("robots N")
    return save_figure(figure, path, dpi=110)
