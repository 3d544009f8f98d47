"""The ``collabot`` command: ``run`` an experiment under Prefect, one ``episode``, or ``doctor``.

Config problems print one line naming the file and field and exit with code 2, before anything
is computed or written.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from collabot.errors import CollabotError

EXIT_USAGE = 2


def _state_dir() -> Path:
    return Path(os.environ.get("COLLABOT_STATE", ".state")).resolve()


def _prepare_prefect() -> None:
    """Embedded default: a temporary Prefect server whose home lives in the project's state folder."""
    state = _state_dir()
    (state / "prefect").mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("PREFECT_HOME", str(state / "prefect"))
    os.environ.setdefault("PREFECT_RESULTS_LOCAL_STORAGE_PATH", str(state / "prefect" / "results"))
    os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "120")
    os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
    os.environ.setdefault("COLLABOT_ARTIFACTS", str(state / "artifacts"))


def cmd_run(args: argparse.Namespace) -> int:
    from collabot.config import (
        DatasetConfig,
        DiffusionBaselineConfig,
        GraspSelectionConfig,
        NightlyConfig,
        PaperConfig,
        PromptAblationConfig,
        TrainingConfig,
        load_run_config,
    )

    config = load_run_config(Path(args.experiment), args.set)
    _prepare_prefect()
    if isinstance(config, DatasetConfig):
        return _run_dataset(config)
    if isinstance(config, TrainingConfig):
        return _run_training(config)
    if isinstance(config, GraspSelectionConfig):
        return _run_grasp_selection(config)
    if isinstance(config, PromptAblationConfig):
        return _run_prompt_ablation(config)
    if isinstance(config, NightlyConfig):
        return _run_nightly(config)
    if isinstance(config, PaperConfig):
        return _run_paper(config)
    if isinstance(config, DiffusionBaselineConfig):
        return _run_dp_baseline(config)
    from collabot.report import success_table
    from flows.experiment import run_experiment
    from flows.grasp_selection import load_providers

    load_providers([config.stages.selection.provider] if config.stages.selection.provider else [])
    outcome = run_experiment(config)
    print(success_table(outcome.results).to_markdown(index=False, floatfmt=".2f"))
    states = ", ".join(f"{count} {name.lower()}" for name, count in sorted(outcome.task_states.items()))
    print(f"task runs: {states}")
    if outcome.computed == 0:
        print("nothing recomputed: every task result came from the cache")
    print("report: " + ", ".join(outcome.report_files))
    return 0


def _run_dataset(config) -> int:
    from flows.dataset import run_dataset

    outcome = run_dataset(config)
    counts = outcome.counts
    print(f"dataset {config.name}: {counts['objects']} objects ({counts['skipped']} skipped), "
          f"{counts['samples']} samples ({counts['train_samples']} train / {counts['test_samples']} test)")
    states = ", ".join(f"{count} {name.lower()}" for name, count in sorted(outcome.task_states.items()))
    print(f"task runs: {states}")
    if outcome.computed == 0:
        print("nothing recomputed: every task result came from the cache")
    print(f"manifest: {outcome.manifest}")
    return 0


def _run_grasp_selection(config) -> int:
    from flows.grasp_selection import grasp_selection_flow, load_providers

    load_providers(config.providers)  # a missing key or SDK is a one-line error before any flow starts
    outcome = grasp_selection_flow(config)
    print(Path(outcome.report_files[0]).read_text())
    _print_states(outcome.task_states, outcome.computed)
    return 1 if outcome.violations else 0


def _run_prompt_ablation(config) -> int:
    from flows.grasp_selection import load_providers
    from flows.prompt_ablation import prompt_ablation_flow

    load_providers(config.providers)
    outcome = prompt_ablation_flow(config)
    print(Path(outcome.report_files[0]).read_text())
    _print_states(outcome.task_states, outcome.computed)
    return 0


def _run_nightly(config) -> int:
    from flows.nightly_benchmark import nightly_benchmark

    outcome = nightly_benchmark(config)
    print(Path(outcome.run_dir, "comparison.md").read_text())
    print(f"run folder: {outcome.run_dir}")
    return 1 if outcome.regressions else 0


def _run_paper(config) -> int:
    from flows.paper_tables import paper_tables

    outcome = paper_tables(config)
    print(Path(config.report_path, "index.md").read_text())
    _print_states(outcome.task_states, outcome.computed)
    print(f"report: {config.report_path} ({outcome.seconds:.0f} s)")
    return 0


def _run_dp_baseline(config) -> int:
    from flows.dp_baseline import run_dp_baseline

    outcome = run_dp_baseline(config)
    print(Path(config.report_path, "table3.md").read_text())
    print(Path(config.report_path, "training.md").read_text())
    _print_states(outcome.task_states, outcome.computed)
    print(f"report: {config.report_path}")
    return 0


def _print_states(states: dict[str, int], computed: int) -> None:
    print("task runs: " + ", ".join(f"{count} {name.lower()}" for name, count in sorted(states.items())))
    if computed == 0:
        print("nothing recomputed: every task result came from the cache")


def _run_training(config) -> int:
    from flows.train_lognet import train_lognet_flow

    outcome = train_lognet_flow(config)
    print(Path(outcome.report).read_text())
    for variant, folder in outcome.models.items():
        print(f"{variant} model: {folder}/best.pt")
    return 0


def cmd_episode(args: argparse.Namespace) -> int:
    from collabot.config import StageOptions, load_experiment, load_task
    from collabot.episode import run_episode
    from collabot.scene import experiment_seeds

    if args.experiment:  # episode k of a task of an experiment: its stages, seed and object instance
        config = load_experiment(Path(args.experiment), args.set)
        names = [entry.task.name for entry in config.tasks]
        if args.task not in names:
            raise CollabotError(f"{args.experiment}: no task {args.task!r} (tasks: {', '.join(names)})")
        index = names.index(args.task)
        entry, stages = config.tasks[index], config.stages
        task = entry.task
        seed, object_seed = experiment_seeds(config.seed, index, args.episode, entry.instances)
    else:
        task, stages, seed, object_seed = load_task(Path(args.task)), StageOptions(), args.seed, None
    video = Path(args.video) if args.video else None
    if video is not None and video.suffix.lower() not in (".mp4", ".gif"):
        raise CollabotError(f"{video}: video must end in .mp4 or .gif")
    from rich.console import Console

    console = Console(stderr=True)
    with console.status("starting") as status:
        result = run_episode(task, stages, seed, episode=args.episode, video=video, object_seed=object_seed,
                             progress=lambda stage: status.update(f"{task.name} seed {seed}: {stage}"))
    for key, value in result.as_row().items():
        print(f"{key}: {value}")
    return 0 if result.success else 1


def cmd_doctor(args: argparse.Namespace) -> int:
    from collabot.doctor import report

    print(report())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="collabot", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run an experiment or dataset YAML under Prefect (cached)")
    run.add_argument("experiment")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a config value, e.g. tasks.0.episodes=1 (repeatable)")
    run.set_defaults(handler=cmd_run)
    episode = commands.add_parser("episode", help="run one episode of a task YAML without Prefect")
    episode.add_argument("task", help="a task YAML, or with --experiment the name of one of its tasks")
    episode.add_argument("--seed", type=int, default=0, help="the episode seed (task YAML only)")
    episode.add_argument("--experiment", help="replay episode --episode of the task of this experiment YAML")
    episode.add_argument("--episode", type=int, default=0, help="episode index (with --experiment)")
    episode.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                         help="override an experiment field (with --experiment)")
    episode.add_argument("--video", help="write an .mp4 or .gif of the rollout")
    episode.set_defaults(handler=cmd_episode)
    doctor = commands.add_parser("doctor", help="rendering backend, package versions, configured providers")
    doctor.set_defaults(handler=cmd_doctor)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except CollabotError as error:
        print(f"collabot: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
