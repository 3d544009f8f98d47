"""Typed configuration: experiments, tasks, robots and stage options.

Every model forbids unknown keys, so a typo in a YAML file is an error that names the field
instead of a silently ignored setting. ``load_experiment`` resolves the task files an experiment
refers to, applies ``--set`` overrides and reports every problem as a ``ConfigError`` naming
the file and the dotted field path.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, model_validator

from collabot.baselines.diffusion_policy.configuration import DiffusionPolicyConfig, PolicySection
from collabot.baselines.options import DemonstrationOptions, DiffusionTrainingOptions, PolicyEvaluationOptions
from collabot.data.options import ObjectSources, SampleOptions
from collabot.errors import ConfigError
from collabot.experiment_options import ExperimentConfig, RunnerOptions
from collabot.grasping.options import AnnotationOptions, PromptVariant
from collabot.lognet.options import TrainingConfig
from collabot.options import (
    FieldError,
    NonNegativeFloat,
    PositiveFloat,
    StrictModel,
    apply_override,
    parse_override,
    read_yaml,
    validate,
)
from collabot.pipeline.options import StageOptions
from collabot.scene.options import TaskConfig
from collabot.study_options import STUDY_KINDS, StudyConfig, slug


class SceneEntry(StrictModel):
    """One fixed scene of a grasp-selection table: a task at one seed (a fixed instance and placement)."""

    label: str  # the row name in the table, e.g. "TABLE-2"
    task: TaskConfig
    seed: Annotated[int, Field(ge=0)] = 0


class GraspSelectionConfig(StrictModel):
    """Root config of a grasp-selection table (``kind: grasp_selection``; the paper's Table I).

    Every scene goes through perception and candidate generation once; every selector (model-free
    names, and VLM provider config files under ``providers``) chooses N of its K candidates, and the
    chosen set's ω, MSV and f_max are computed with the object's true mass and centre of mass.
    """

    kind: Literal["grasp_selection"] = "grasp_selection"
    name: str
    scenes: list[SceneEntry]
    selectors: list[Literal["geometric", "random", "optimal"]] = ["geometric", "optimal", "random"]
    providers: list[str] = Field(default_factory=list)  # configs/vlm/*.yaml
    prompt_variant: str = "full"
    # candidate sources whose K candidates per scene are checked on the true mesh (candidates.md);
    # the selectors choose from ``stages.grasping.source``'s
    candidate_sources: list[Literal["analytic", "lognet"]] = Field(default_factory=list)
    stages: StageOptions = StageOptions()
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


class PromptAblationConfig(StrictModel):
    """Root config of the prompt ablation (``kind: prompt_ablation``; the paper's Table II).

    The same table seen from different robot cameras (``views``: one scene entry per placement);
    each provider answers with every prompt ``variant``. A selection succeeds when its f_max
    problem is feasible and the grasp set is IK-feasible. With no provider the model-free
    ``selectors`` run instead (prompt variants do not apply to them), and the table says so.
    """

    kind: Literal["prompt_ablation"] = "prompt_ablation"
    name: str
    views: list[SceneEntry]
    variants: list[PromptVariant] = ["w/o ABC", "w/o BC", "w/o B", "w/o C", "full"]
    providers: list[str] = Field(default_factory=list)  # configs/vlm/*.yaml
    selectors: list[Literal["geometric", "random", "optimal"]] = ["geometric", "optimal", "random"]
    stages: StageOptions = StageOptions()
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


class DatasetConfig(StrictModel):
    """Root config of a dataset run (``kind: dataset``): objects, annotation, samples, storage."""

    kind: Literal["dataset"] = "dataset"
    name: str
    seed: Annotated[int, Field(ge=0)] = 0
    objects: ObjectSources
    annotation: AnnotationOptions = AnnotationOptions()
    samples: SampleOptions = SampleOptions()
    train_fraction: Annotated[float, Field(gt=0, lt=1)] = 0.7
    shard_size: Annotated[int, Field(ge=1)] = 4096
    output_dir: str = Field(default="", description="defaults to datasets/<name>")
    task_runner: Literal["threads", "processes"] = "threads"  # processes sidestep the GIL for CPU-bound work
    max_workers: Annotated[int, Field(ge=1)] = 2

    @property
    def output_path(self) -> Path:
        return Path(self.output_dir or f"datasets/{self.name}")


MicroBenchmark = Literal["grasp_metrics", "object_path", "toppra", "rollout"]  # collabot.benchmarking


class NightlyThresholds(StrictModel):
    """How much worse than the previous nightly run a figure must be to count as a regression.

    A success rate regresses when it dropped by more than ``success_drop`` *and* the drop is outside
    the noise of its episodes (``significance``; ``collabot.report.nightly.is_regression`` says which
    test decided).

    ``min_time_increase_s`` keeps millisecond stages (scene, selection) from flagging on clock
    noise: a time must also have grown by this many seconds. Real-time factors (higher is better)
    use ``time_increase`` on the time they stand for: a drop from 5× to 4× is a 25% increase.
    """

    success_drop: Annotated[float, Field(ge=0, le=1)] = 0.1  # absolute drop of a success rate
    # ... that must also be outside the noise: the exact McNemar test on the two nights' episodes
    # (or, without the previous night's episodes, the current rate's Wilson interval) at this level
    significance: Annotated[float, Field(gt=0, lt=1)] = 0.05
    time_increase: PositiveFloat = 0.25  # relative increase of a time
    min_time_increase_s: NonNegativeFloat = 0.05


class NightlyConfig(StrictModel):
    """Root config of the nightly benchmark (``kind: nightly``): a fixed episode suite and
    micro-benchmarks, compared with the previous nightly run of the same ``name``.

    In the YAML, ``experiment`` is an experiment file (relative to this file or the working
    directory) or an inline experiment mapping, and ``experiment_overrides`` (``key=value``, as
    ``collabot run --set``) shrink it to the nightly suite; both are resolved when the file is
    loaded. Run folders ``<history_dir>/<timestamp>/`` keep each night's figures; ``report_dir``
    (default: ``history_dir``) holds the latest comparison and ``latest.json``.
    """

    kind: Literal["nightly"] = "nightly"
    name: str
    experiment: ExperimentConfig
    micro: list[MicroBenchmark] = ["grasp_metrics", "object_path", "toppra", "rollout"]
    repeats: Annotated[int, Field(ge=1)] = 5  # timed calls per micro-benchmark (the median is the figure)
    thresholds: NightlyThresholds = NightlyThresholds()
    history_dir: str = "reports/nightly"
    report_dir: str = Field(default="", description="defaults to history_dir")

    @property
    def history_path(self) -> Path:
        return Path(self.history_dir)

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or self.history_dir)


class DiffusionBaselineConfig(StrictModel):
    """Root config of the Diffusion Policy baseline (``kind: dp_baseline``).

    ``experiment`` (a file relative to this one, or a mapping, shrunk by ``experiment_overrides``
    as for the nightly benchmark) is CollaBot's Table III run: its pipeline is the expert, its
    tasks are the ones demonstrated and its episodes the ones evaluated. One policy is trained per
    task, as the paper does.
    """

    kind: Literal["dp_baseline"] = "dp_baseline"
    name: str
    experiment: ExperimentConfig
    demonstrations: DemonstrationOptions = DemonstrationOptions()
    policy: PolicySection = DiffusionPolicyConfig()
    training: DiffusionTrainingOptions = DiffusionTrainingOptions()
    evaluation: PolicyEvaluationOptions = PolicyEvaluationOptions()
    runner: RunnerOptions = RunnerOptions()
    # CollaBot's episodes.csv of the same experiment (a Table III run), shown beside the baseline
    collabot_episodes: str = ""
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


PAPER_SECTIONS = {"table1": "grasp_selection", "table2": "prompt_ablation", "table3": "experiment",
                  "lognet": "training"}


class PaperConfig(StrictModel):
    """Root config of the paper's tables (``kind: paper``): Table I, Table II, Table III with its
    failure analysis and component timings, and the LoGNet comparison, in one report folder.

    In the YAML each section is a config file (relative to this file or the working directory) or
    ``{file: ..., overrides: [key=value, ...]}``, which shrinks it (fewer episodes, a smaller
    training) the way ``collabot run --set`` would; both are resolved when the file is loaded.
    Each section's own report goes to ``<report_dir>/<section>/`` (``report_dir`` defaults to
    ``reports/<name>``); the combined tables, plots and provenance sit at the top of the folder.
    """

    kind: Literal["paper"] = "paper"
    name: str
    table1: GraspSelectionConfig
    table2: PromptAblationConfig
    table3: ExperimentConfig
    lognet: TrainingConfig
    # the Diffusion Policy baseline, evaluated on table3's episodes: its row joins Table III
    dp_baseline: DiffusionBaselineConfig | None = None
    # optional studies, each a section of the index and the HTML page (configs/experiments/*.yaml)
    ablation: StudyConfig | None = None
    robustness: StudyConfig | None = None
    scaling: StudyConfig | None = None
    report_dir: str = Field(default="", description="defaults to reports/<name>")

    @model_validator(mode="after")
    def _study_kinds(self) -> PaperConfig:
        for section in STUDY_KINDS:
            study = getattr(self, section)
            if study is not None and study.kind != section:
                raise FieldError(section, f"must be a kind {section} study, got kind {study.kind}")
        return self

    @model_validator(mode="after")
    def _baseline_on_table3(self) -> PaperConfig:
        if self.dp_baseline is not None:
            theirs, ours = self.dp_baseline.experiment, self.table3
            same_tasks = [t.model_dump() for t in theirs.tasks] == [t.model_dump() for t in ours.tasks]
            if theirs.seed != ours.seed or not same_tasks:
                raise ValueError("dp_baseline.experiment must run table3's episodes (the same seed and tasks)")
        return self

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or f"reports/{self.name}")


def _apply(data: dict, overrides: list[str] | tuple[str, ...]) -> None:
    """Apply ``key=value`` overrides (``--set`` syntax) to ``data`` in order."""
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, keys, value)


def _override_list(value: object, path: Path, field: str) -> list[str]:
    """``value`` if it is a list of override strings, else a one-line error naming ``field``."""
    if not isinstance(value, list) or not all(isinstance(text, str) for text in value):
        raise ConfigError("must be a list of key=value strings", file=str(path), field=field)
    return value


def load_task(path: Path) -> TaskConfig:
    """Load and validate one task file."""
    return validate(TaskConfig, read_yaml(path), str(path))  # type: ignore[return-value]


def load_experiment(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> ExperimentConfig:
    """Load an experiment YAML, inline its task files, apply overrides and validate.

    Task entries may give ``task: path/to/task.yaml`` (relative to the experiment file's folder
    or to the working directory) or an inline mapping.
    """
    data = read_yaml(path)
    _inline_tasks(data, "tasks", path)
    _apply(data, overrides)
    return validate(ExperimentConfig, data, str(path))  # type: ignore[return-value]


def _inline_tasks(data: dict, key: str, path: Path) -> None:
    """Replace every ``task: file.yaml`` of the list ``data[key]`` with the file's validated content."""
    entries = data.get(key)
    if isinstance(entries, list):
        for entry in entries:
            if isinstance(entry, dict) and isinstance(entry.get("task"), str):
                task_file = _resolve(entry["task"], path.parent)
                entry["task"] = read_yaml(task_file)
                validate(TaskConfig, entry["task"], str(task_file))  # errors name the task file


RunConfig = (StudyConfig | ExperimentConfig | DatasetConfig | TrainingConfig | GraspSelectionConfig
             | PromptAblationConfig | NightlyConfig | PaperConfig | DiffusionBaselineConfig)


def load_run_config(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> RunConfig:
    """Load what ``collabot run`` was given: by its ``kind`` a dataset, a training, a grasp-selection,
    a prompt-ablation, a nightly, a paper-tables, a Diffusion Policy baseline, a study (ablation,
    robustness, scaling) or an experiment config."""
    data = read_yaml(path)
    if data.get("kind") == "nightly":
        return _with_experiment(data, path, overrides)
    if data.get("kind") == "dp_baseline":
        return _with_experiment(data, path, overrides, DiffusionBaselineConfig)
    if data.get("kind") == "paper":
        return _paper(data, path, overrides)
    if data.get("kind") in STUDY_KINDS:
        return _study(data, path, overrides)
    kinds = {"dataset": DatasetConfig, "training": TrainingConfig, "grasp_selection": GraspSelectionConfig,
             "prompt_ablation": PromptAblationConfig}
    if data.get("kind") in kinds:
        _inline_tasks(data, "scenes", path)
        _inline_tasks(data, "views", path)
        if isinstance(data.get("providers"), list):  # provider files, like task files, relative to this one
            data["providers"] = [str(_resolve(p, path.parent)) if isinstance(p, str) else p
                                 for p in data["providers"]]
        _apply(data, overrides)
        return validate(kinds[data["kind"]], data, str(path))  # type: ignore[return-value]
    return load_experiment(path, overrides)


def _resolve(reference: str, folder: Path) -> Path:
    candidate = folder / reference
    return candidate if candidate.exists() else Path(reference)


def load_nightly(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> NightlyConfig:
    """Load a nightly-benchmark YAML (``kind: nightly`` may be left out): its experiment resolved
    and shrunk by ``experiment_overrides``, then ``overrides`` (``experiment.tasks.0.episodes=1``)."""
    return _with_experiment(read_yaml(path), path, overrides)


def _wrapped_experiment(data: dict, path: Path) -> tuple[dict, Path]:
    """The experiment a wrapping config names (a file, relative to it, or a mapping) with its task
    files inlined and ``experiment_overrides`` applied (popped from ``data``), and the file its
    errors are to name."""
    experiment, source = data.get("experiment"), path
    if isinstance(experiment, str):
        source = _resolve(experiment, path.parent)
        experiment = read_yaml(source)
    if not isinstance(experiment, dict):
        raise ConfigError("must name an experiment file or hold an experiment mapping", file=str(path),
                          field="experiment")
    _inline_tasks(experiment, "tasks", source)
    shrink = _override_list(data.pop("experiment_overrides", []), path, "experiment_overrides")
    _apply(experiment, shrink)
    return experiment, source


def _with_experiment(data: dict, path: Path, overrides: list[str] | tuple[str, ...],
                     model: type[NightlyConfig | DiffusionBaselineConfig] = NightlyConfig,
                     ) -> NightlyConfig | DiffusionBaselineConfig:
    """Inline the experiment (its errors name the experiment file), apply both override lists, validate
    as ``model`` (a nightly or a Diffusion Policy baseline: both wrap one experiment)."""
    experiment, source = _wrapped_experiment(data, path)
    validate(ExperimentConfig, experiment, str(source))
    data["experiment"] = experiment
    if isinstance(data.get("collabot_episodes"), str) and data["collabot_episodes"]:
        episodes = _resolve(data["collabot_episodes"], path.parent)  # like the experiment: relative to this file
        if not episodes.is_file():
            raise ConfigError(f"file not found: {data['collabot_episodes']}", file=str(path), field="collabot_episodes")
        data["collabot_episodes"] = str(episodes)
    _apply(data, overrides)
    return validate(model, data, str(path))  # type: ignore[return-value]


def load_paper(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> PaperConfig:
    """Load a paper-tables YAML (``kind: paper`` may be left out): every section's file loaded with
    its own overrides, then ``overrides`` (``table3.runner.kind=processes``) on the whole."""
    return _paper(read_yaml(path), path, overrides)


def _paper(data: dict, path: Path, overrides: list[str] | tuple[str, ...]) -> PaperConfig:
    """Resolve each section to its validated config (errors name the section's file), apply
    ``overrides``, validate the whole."""
    optional = {name: name for name in ("dp_baseline", *STUDY_KINDS) if name in data}
    for section, kind in {**PAPER_SECTIONS, **optional}.items():
        entry = data.get(section)
        if isinstance(entry, str):
            entry = {"file": entry}
        if not isinstance(entry, dict) or not isinstance(entry.get("file"), str) or \
                set(entry) - {"file", "overrides"}:
            raise ConfigError("must be a config file or {file: ..., overrides: [...]}", file=str(path),
                              field=section)
        shrink = _override_list(entry.get("overrides", []), path, f"{section}.overrides")
        source = _resolve(entry["file"], path.parent)
        loaded = load_run_config(source, shrink)
        found = getattr(loaded, "kind", "experiment")
        if found != kind:
            raise ConfigError(f"{source} is a {found} config, {section} needs kind {kind}", file=str(path),
                              field=section)
        data[section] = loaded.model_dump(mode="json")
    _apply(data, overrides)
    return validate(PaperConfig, data, str(path))  # type: ignore[return-value]


def load_study(path: Path, overrides: list[str] | tuple[str, ...] = ()) -> StudyConfig:
    """Load an ablation, robustness or scaling study: its experiment resolved, then every variant."""
    return _study(read_yaml(path), path, overrides)


def _study(data: dict, path: Path, overrides: list[str] | tuple[str, ...]) -> StudyConfig:
    """Inline the experiment and apply ``experiment_overrides`` and ``overrides`` (which may reach
    into ``experiment.`` and ``variants.``), then build each variant's experiment from the base's
    data with its own overrides. Errors name the variant whose overrides fail."""
    data["experiment"], source = _wrapped_experiment(data, path)
    _apply(data, overrides)  # may replace the experiment or reach into it
    experiment = data["experiment"]
    data["experiment"] = validate(ExperimentConfig, experiment, str(source)).model_dump(mode="json")
    variants = data.get("variants")
    if not isinstance(variants, list) or not variants:
        raise ConfigError("must list at least one variant", file=str(path), field="variants")
    folders = {slug(str(data.get("base_name", "base")))}
    for k, variant in enumerate(variants):
        if not isinstance(variant, dict):
            raise ConfigError("must be a mapping with name and overrides", file=str(path), field=f"variants.{k}")
        folder = slug(str(variant.get("name", k)))
        if folder in folders:
            raise ConfigError(f"{variant.get('name')!r} names the same report folder as an earlier row "
                              f"(runs/{folder}): give rows names that differ in letters or digits", file=str(path),
                              field=f"variants.{k}.name")
        folders.add(folder)
        changes = _override_list(variant.get("overrides", []), path, f"variants.{k}.overrides")
        run = copy.deepcopy(experiment)
        try:
            _apply(run, changes)
            variant["experiment"] = validate(ExperimentConfig, run, str(source)).model_dump(mode="json")
        except ConfigError as error:
            raise ConfigError(f"variant {variant.get('name', k)!r}: {error}", file=str(path),
                              field=f"variants.{k}.overrides") from None
    return validate(StudyConfig, data, str(path))  # type: ignore[return-value]
