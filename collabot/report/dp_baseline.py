"""``reports/<dp baseline>/``: the Diffusion Policy's Table III row, its training budget and curves,
its failures, and every demonstration attempt and evaluation episode."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from collabot.artifacts import atomic_path, atomic_write_text
from collabot.baselines.demonstrations import DemoAttempt
from collabot.baselines.task_policy import PolicyEpisode, TrainingSummary
from collabot.config import DiffusionBaselineConfig
from collabot.errors import ConfigError
from collabot.report.latex import write_latex_table
from collabot.report.markdown import write_csv
from collabot.report.table3 import best_row, measured_success_layout

METHOD = "Diffusion Policy (ours)"


def budget_table(attempts: Mapping[str, Sequence[DemoAttempt]], summaries: Mapping[str, TrainingSummary],
                 demos_per_task: int) -> pd.DataFrame:
    """Per task: demonstrations kept of the attempts made, and what training the policy cost."""
    rows = []
    for task, made in attempts.items():
        summary = summaries.get(task)
        row = {"task": task, "expert attempts": len(made), "expert successes": sum(a.success for a in made),
               "demonstrations": summary.demonstrations if summary else 0, "target": demos_per_task}
        if summary:
            row.update({"control steps": summary.steps, "windows / epoch": summary.windows,
                        "epochs": summary.epochs, "samples seen": summary.samples,
                        "train time [s]": round(summary.seconds, 1), "device": summary.device,
                        "parameters": summary.parameters, "final loss": round(summary.losses[-1], 4)})
        rows.append(row)
    return pd.DataFrame(rows)


def failure_table(episodes: Sequence[PolicyEpisode]) -> pd.DataFrame:
    """Evaluation episodes per task and failure category (PROTOCOL.md's checks, first failing one)."""
    frame = pd.DataFrame([dataclasses.asdict(e) for e in episodes])
    frame["outcome"] = frame["failure_category"].where(~frame["success"], "success")
    return frame.pivot_table(index="task", columns="outcome", values="episode", aggfunc="count", fill_value=0,
                             sort=False).reset_index()


def plot_losses(summaries: Mapping[str, TrainingSummary], path: Path) -> Path:
    """Training loss (ε-prediction MSE) per epoch of every task's policy."""
    figure, ax = plt.subplots(figsize=(5.5, 3.2))
    for task, summary in summaries.items():
        ax.plot(range(1, len(summary.losses) + 1), summary.losses, label=task)
    ax.set_xlabel("epoch")
    ax.set_ylabel("noise-prediction loss")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    figure.tight_layout()
    with atomic_path(path) as target:
        figure.savefig(target, dpi=120, format="png")
    plt.close(figure)
    return path


def write_dp_report(config: DiffusionBaselineConfig, attempts: Mapping[str, Sequence[DemoAttempt]],
                    summaries: Mapping[str, TrainingSummary], episodes: Sequence[PolicyEpisode]) -> list[Path]:
    """Every file of the baseline's report folder (atomically)."""
    folder = config.report_path
    dp = pd.DataFrame([dataclasses.asdict(e) for e in episodes])
    measured = []
    if config.collabot_episodes:
        source = Path(config.collabot_episodes)
        if not source.is_file():
            raise ConfigError("file not found", file=str(source), field="collabot_episodes")
        measured.append(("CollaBot (ours)", pd.read_csv(source)))
    measured.append((METHOD, dp))
    success = measured_success_layout(measured)
    budget = budget_table(attempts, summaries, config.demonstrations.demos_per_task)
    failures = failure_table(episodes)
    curves = pd.DataFrame([{"task": task, "epoch": k, "loss": loss}
                           for task, summary in summaries.items() for k, loss in enumerate(summary.losses)])
    attempt_rows = pd.DataFrame([{"task": task, "attempt": k, **dataclasses.asdict(a)}
                                 for task, made in attempts.items() for k, a in enumerate(made)])
    policy = config.policy
    footer = (
        f"Successes out of the evaluation episodes per task: the scenes, seeds and checks of "
        f"`{config.experiment.name}` (PROTOCOL.md). *{METHOD}*: one low-dimensional Diffusion Policy per task "
        f"(every robot's joints and gripper, the object's and the goal's pose; obs horizon {policy.obs_horizon}, "
        f"prediction horizon {policy.pred_horizon}, action horizon {policy.action_horizon}, U-Net "
        f"{list(policy.down_dims)}, {policy.sampler.upper()} with {policy.num_inference_steps} steps), trained on "
        f"CollaBot's successful rollouts at {config.demonstrations.control_hz:g} Hz. Training budget: "
        f"`training.md`. Each episode runs at most {config.evaluation.time_limit_factor:g} × the task's longest "
        f"demonstration and stops at the first check that can no longer pass.")
    bold = [(best_row(success, c), c) for c in success.columns[1:]]
    return [
        atomic_write_text(folder / "table3.md", f"# Table III with the Diffusion Policy baseline\n\n"
                                                f"{success.to_markdown(index=False)}\n\n{footer}\n"),
        write_csv(folder / "table3.csv", success),
        write_latex_table(folder / "table3.tex", success, "Success per task with the Diffusion Policy baseline",
                          "tab:dp-success", bold),
        atomic_write_text(folder / "training.md", "# Diffusion Policy: demonstrations and training budget\n\n"
                                                  f"{budget.to_markdown(index=False)}\n\n"
                                                  "Per task: expert (CollaBot) attempts made and kept as "
                                                  "demonstrations, and the policy's training (samples = training "
                                                  "windows seen; time is wall time on the device named).\n"),
        write_csv(folder / "training.csv", budget),
        write_csv(folder / "training_curves.csv", curves),
        plot_losses(summaries, folder / "training_curves.png"),
        atomic_write_text(folder / "failures.md", "# Diffusion Policy: evaluation outcomes\n\n"
                                                  f"{failures.to_markdown(index=False)}\n\n"
                                                  "Episodes per task by the first failing check (PROTOCOL.md).\n"),
        write_csv(folder / "episodes.csv", dp),
        write_csv(folder / "attempts.csv", attempt_rows),
    ]
