"""The ``collabot`` command: ``run`` an experiment under Prefect, one ``episode``, the ``dag``, ``compare``
two report folders, or ``doctor``.

Config problems print one line naming the file and field and exit with code 2, before anything
is computed or written.
"""

from __future__ import annotations

import argparse
import importlib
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
    os.environ.setdefault("DO_NOT_TRACK", "1")  # the client's telemetry too (and its first-run notice)


def cmd_run(args: argparse.Namespace) -> int:
    from collabot.config import load_run_config

    config = load_run_config(Path(args.experiment), args.set)
    _prepare_prefect()
    from flows.console import configure_logging, send_exit_output_to  # before Prefect is imported

    log = configure_logging(_state_dir(), args.verbose)
    send_exit_output_to(log)
    from flows.state_init import initialise_once

    initialise_once(Path(os.environ["PREFECT_HOME"]))  # a fresh state's database, by one run at a time
    run, summarize = _kinds(type(config).__name__)
    from flows.progress import reporting

    with _progress_display() as reporter, reporting(reporter):
        outcome = run(config)
    code = summarize(config, outcome)
    print(f"full log: {log}")
    return code


def _progress_display():
    """Bars with an ETA on a terminal; one plain line per finished unit in a log or CI."""
    from contextlib import nullcontext

    from flows.progress import PlainProgress, RichProgress

    if sys.stdout.isatty():
        from rich.console import Console

        return RichProgress(Console())
    return nullcontext(PlainProgress(sys.stdout))


def _kinds(kind: str) -> tuple:
    """The flow that runs a ``kind`` of config (its class name) and what is printed of its outcome.

    Only that flow's module is imported: an experiment's run does not pay for torch (the LoGNet
    and Diffusion Policy flows) or the nightly benchmark's modules. A flow that asks VLM providers
    has them loaded first: a missing key or SDK is a one-line error before any flow starts.
    """
    module, name, providers, printer = _KINDS[kind]
    flow = getattr(importlib.import_module(module), name)
    if providers is None:
        return flow, printer

    def run(config):
        from flows.grasp_selection import load_providers

        load_providers(providers(config))
        return flow(config)

    return run, printer


def _print_study(config, outcome) -> int:
    print((config.report_path / "study.md").read_text())
    _print_states(outcome.task_states, outcome.computed)
    print(f"report: {config.report_path / 'index.html'}")
    return 0


def _print_experiment(config, outcome) -> int:
    from collabot.report import success_table

    print(success_table(outcome.results).to_markdown(index=False, floatfmt=".2f"))
    _print_states(outcome.task_states, outcome.computed)
    print("report: " + ", ".join(outcome.report_files))
    return 0


def _print_dataset(config, outcome) -> int:
    counts = outcome.counts
    print(f"dataset {config.name}: {counts['objects']} objects ({counts['skipped']} skipped), "
          f"{counts['samples']} samples ({counts['train_samples']} train / {counts['test_samples']} test)")
    _print_states(outcome.task_states, outcome.computed)
    print(f"manifest: {outcome.manifest}")
    return 0


def _print_grasp_selection(config, outcome) -> int:
    _print_report_file(config, outcome)
    return 1 if outcome.violations else 0


def _print_report_file(config, outcome) -> int:
    print(Path(outcome.report_files[0]).read_text())
    _print_states(outcome.task_states, outcome.computed)
    return 0


def _print_nightly(config, outcome) -> int:
    print(Path(outcome.run_dir, "comparison.md").read_text())
    print(f"run folder: {outcome.run_dir}")
    return 1 if outcome.regressions else 0


def _print_paper(config, outcome) -> int:
    """Table III and where everything is: the whole index (70+ lines) is a file to open, not to scroll."""
    folder = config.report_path
    print(Path(folder, "table3.md").read_text().split("\n\n")[1])
    tables = ", ".join(path.stem for path in sorted(folder.glob("*.md")) if path.stem != "index")
    print(f"every table ({tables}): {folder / 'index.md'}")
    _print_states(outcome.task_states, outcome.computed)
    print(f"report: {folder} ({outcome.seconds:.0f} s)")
    return 0


def _print_dp_baseline(config, outcome) -> int:
    print(Path(config.report_path, "table3.md").read_text())
    print(Path(config.report_path, "training.md").read_text())
    _print_states(outcome.task_states, outcome.computed)
    print(f"report: {config.report_path}")
    return 0


def _print_states(states: dict[str, int], computed: int) -> None:
    print("task runs: " + ", ".join(f"{count} {name.lower()}" for name, count in sorted(states.items())))
    if computed == 0:
        print("nothing recomputed: every task result came from the cache")


def _print_training(config, outcome) -> int:
    print(Path(outcome.report).read_text())
    for variant, folder in outcome.models.items():
        print(f"{variant} model: {folder}/best.pt")
    return 0


def cmd_episode(args: argparse.Namespace) -> int:
    from collabot.config import load_experiment, load_task
    from collabot.pipeline import run_episode
    from collabot.pipeline.options import StageOptions
    from flows.runners import artifact_store

    if args.experiment:  # episode k of a task of an experiment: its stages, seed and object instance
        config = load_experiment(Path(args.experiment), args.set)
        names = [entry.task.name for entry in config.tasks]
        if args.task not in names:
            raise CollabotError(f"{args.experiment}: no task {args.task!r} (tasks: {', '.join(names)})")
        index = names.index(args.task)
        entry, stages = config.tasks[index], config.stages
        task = entry.task
        seed, object_seed = entry.episode_seeds(config.seed, index, args.episode)
    else:
        task, stages, seed, object_seed = load_task(Path(args.task)), StageOptions(), args.seed, None
    store = artifact_store(config.runner if args.experiment else None)
    video = Path(args.video) if args.video else None
    if video is not None and video.suffix.lower() not in (".mp4", ".gif"):
        raise CollabotError(f"{video}: video must end in .mp4 or .gif")
    from rich.console import Console

    console = Console(stderr=True)
    with console.status("starting") as status:
        result = run_episode(task, stages, seed, store, episode=args.episode, video=video, object_seed=object_seed,
                             progress=lambda stage: status.update(f"{task.name} seed {seed}: {stage}"))
    from collabot.report.episode_summary import episode_json, episode_summary

    print(episode_json(result) if args.json else episode_summary(result, video))
    return 0 if result.success else 1


def cmd_dag(args: argparse.Namespace) -> int:
    from collabot.pipeline.dag import mermaid

    print(mermaid())
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from collabot.report.compare import compare_reports

    for folder in (args.first, args.second):
        if not Path(folder).is_dir():
            raise CollabotError(f"{folder}: not a report folder")
    problems, compared = compare_reports(Path(args.first), Path(args.second))
    for line in problems:
        print(line)
    print(f"{compared} tables compared (timings aside): " + (f"{len(problems)} differences" if problems
                                                              else "identical"))
    return 1 if problems else 0


def cmd_html(args: argparse.Namespace) -> int:
    from collabot.report.html import write_html_report

    folder = Path(args.folder)
    if not folder.is_dir():
        raise CollabotError(f"{folder}: not a report folder")
    print(write_html_report(folder))
    return 0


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
    run.add_argument("--verbose", action="store_true",
                     help="print Prefect's per-task log lines too (they always go to the run's log file)")
    run.set_defaults(handler=cmd_run)
    episode = commands.add_parser("episode", help="run one episode of a task YAML without Prefect")
    episode.add_argument("task", help="a task YAML, or with --experiment the name of one of its tasks")
    episode.add_argument("--seed", type=int, default=0, help="the episode seed (task YAML only)")
    episode.add_argument("--experiment", help="replay episode --episode of the task of this experiment YAML")
    episode.add_argument("--episode", type=int, default=0, help="episode index (with --experiment)")
    episode.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                         help="override an experiment field (with --experiment)")
    episode.add_argument("--video", help="write an .mp4 or .gif of the rollout")
    episode.add_argument("--json", action="store_true", help="print the episode's full row as JSON")
    episode.set_defaults(handler=cmd_episode)
    dag = commands.add_parser("dag", help="print the episode pipeline's stages and their inputs (Mermaid text)")
    dag.set_defaults(handler=cmd_dag)
    compare = commands.add_parser("compare", help="compare two report folders' tables, timings aside")
    compare.add_argument("first")
    compare.add_argument("second")
    compare.set_defaults(handler=cmd_compare)
    page = commands.add_parser("html", help="(re)write a report folder's index.html from the files it holds")
    page.add_argument("folder")
    page.set_defaults(handler=cmd_html)
    doctor = commands.add_parser("doctor", help="rendering backend, package versions, configured providers")
    doctor.set_defaults(handler=cmd_doctor)
    return parser


# config kind -> (flow module, flow, the VLM provider files it needs or None, outcome printer)
_KINDS = {
    "ExperimentConfig": ("flows.experiment", "run_experiment",
                         lambda c: [c.stages.selection.provider] if c.stages.selection.provider else [],
                         _print_experiment),
    "GraspSelectionConfig": ("flows.grasp_selection", "grasp_selection_flow", lambda c: c.providers,
                             _print_grasp_selection),
    "PromptAblationConfig": ("flows.prompt_ablation", "prompt_ablation_flow", lambda c: c.providers,
                             _print_report_file),
    "DatasetConfig": ("flows.dataset", "run_dataset", None, _print_dataset),
    "TrainingConfig": ("flows.train_lognet", "train_lognet_flow", None, _print_training),
    "NightlyConfig": ("flows.nightly_benchmark", "nightly_benchmark", None, _print_nightly),
    "PaperConfig": ("flows.paper_tables", "paper_tables", None, _print_paper),
    "DiffusionBaselineConfig": ("flows.dp_baseline", "run_dp_baseline", None, _print_dp_baseline),
    "StudyConfig": ("flows.study", "run_study", None, _print_study),
}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except CollabotError as error:
        print(f"collabot: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
