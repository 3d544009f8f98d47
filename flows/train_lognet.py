"""``collabot run configs/training/<name>.yaml``: dataset(s) → LoGNet training → evaluation report.

The dataset named by the config is built through its own cached flow; with
``whole_view_baseline`` its whole-view twin (same objects, grasps and reference points, the
entire view instead of the local crop) is built and a second network trained on it, so the eval
table measures the scale mismatch rather than asserting it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from prefect import flow, get_run_logger

from collabot.artifacts import file_digest
from collabot.config import DatasetConfig, load_run_config
from collabot.data.shards import read_manifest
from collabot.errors import ConfigError
from collabot.lognet.options import TrainingConfig
from collabot.lognet.shipped import ship_checkpoint
from flows.dataset import run_dataset
from flows.progress import CACHED, Tracker
from flows.states import StateCounter
from tasks.training import evaluate_models, train_model


@dataclass(frozen=True)
class TrainingOutcome:
    """The report written, the model folders, and how many task runs (datasets included) were
    computed versus read from the cache."""

    report: str
    models: dict[str, str]
    task_states: dict[str, int]

    @property
    def computed(self) -> int:
        return self.task_states.get("Completed", 0)


def dataset_config(config: TrainingConfig) -> DatasetConfig:
    """The dataset config a training run uses: a YAML file's, or the one recorded in a folder's manifest."""
    source = Path(config.dataset)
    if source.suffix in (".yaml", ".yml"):
        loaded = load_run_config(source)
        if not isinstance(loaded, DatasetConfig):
            raise ConfigError(f"{source}: not a dataset config (kind: dataset)", field="dataset")
        return loaded
    manifest = read_manifest(source)
    return DatasetConfig(**{**manifest["generator"]["config"], "output_dir": str(source)})


def whole_view_twin(config: DatasetConfig) -> DatasetConfig:
    """The same dataset with whole-view crops, in a sibling folder."""
    samples = config.samples.model_copy(update={"crop_mode": "whole"})
    return config.model_copy(update={"name": f"{config.name}_whole", "samples": samples,
                                     "output_dir": f"{config.output_path}_whole"})


@flow(name="train-lognet", flow_run_name="train-lognet-{config.name}", log_prints=True)
def train_lognet_flow(config: TrainingConfig) -> TrainingOutcome:
    """Build the data, train LoGNet (and the whole-view baseline), evaluate, write ``reports/lognet``."""
    logger = get_run_logger()
    datasets = {"local": dataset_config(config)}
    if config.whole_view_baseline:
        datasets["whole"] = whole_view_twin(datasets["local"])
    runs, call = {}, StateCounter()
    tracker = Tracker(f"LoGNet {config.name}", len(datasets) + 1, "trainings and evaluation")
    for variant, data in datasets.items():
        call.states.update(run_dataset(data).task_states)
        folder = data.output_path.resolve()
        digest = file_digest(folder / "manifest.json")
        task = train_model
        if not (config.output_path / variant / "best.pt").is_file():
            task = train_model.with_options(refresh_cache=True)  # the model folder was removed: retrain
        model = call(task, config, str(folder), digest, variant)
        runs[variant] = {"dataset": str(folder), "model": model,
                         "digest": file_digest(Path(model) / "best.pt")}
        logger.info("%s model: %s", variant, model)
        tracker.tick(call.last == CACHED, f"{variant} model")
    evaluate = evaluate_models
    if not (config.report_path / "eval.md").is_file():
        evaluate = evaluate_models.with_options(refresh_cache=True)  # the report was removed: write it again
    report = call(evaluate, config, runs["local"], runs.get("whole"))
    tracker.tick(call.last == CACHED, "evaluation")
    logger.info("report: %s", report)
    if config.ship_dir:
        shipped = ship_checkpoint(config, Path(runs["local"]["model"]) / "best.pt", Path(runs["local"]["dataset"]),
                                  config.report_path / "eval.csv", Path(config.ship_dir))
        logger.info("shipped: %s", shipped)
    return TrainingOutcome(report, {variant: run["model"] for variant, run in runs.items()}, dict(call.states))
