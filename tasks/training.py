"""LoGNet tasks: train one model on one dataset folder, then evaluate the models against the baselines."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from prefect import get_run_logger, task
from prefect.artifacts import create_progress_artifact, create_table_artifact, update_progress_artifact

from collabot.artifacts import atomic_write_text
from collabot.data.shards import read_manifest, read_split
from collabot.grasping.options import AnnotationOptions
from collabot.lognet.evaluation import (
    check_validity,
    close_predictions,
    evaluation_subset,
    object_frame_poses,
    predict_analytic,
    predict_lognet,
    score,
)
from collabot.lognet.options import TrainingConfig
from collabot.lognet.runtime import load_checkpoint
from collabot.lognet.training import EpochRecord, read_metrics, train_lognet, training_digest
from collabot.provenance import write_provenance
from collabot.report.html import write_html_report
from collabot.report.lognet import write_lognet_report
from tasks.cache import cached_task_options

LOCAL, CLOSED = "LoGNet (local crop)", "LoGNet + closing step"
STAGE_VERSIONS = {"training": "2", "lognet-eval": "4"}


def _artifact_key(text: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in text.lower())


@task(name="train-lognet", task_run_name="train-lognet-{variant}",
      **cached_task_options("training", STAGE_VERSIONS["training"]))
def train_model(config: TrainingConfig, dataset_folder: str, manifest_digest: str, variant: str) -> str:
    """Train (resuming when a checkpoint of the same settings exists); returns the model folder.

    ``manifest_digest`` is an input so that a regenerated dataset misses the cache.
    """
    logger = get_run_logger()
    out = config.output_path / variant
    progress = create_progress_artifact(0.0, key=_artifact_key(f"train-{config.name}-{variant}"),
                                        description=f"LoGNet {config.name} ({variant}): epochs done")

    def report(record: EpochRecord) -> None:
        update_progress_artifact(progress, 100.0 * (record.epoch + 1) / config.epochs)
        logger.info("%s epoch %d: train %.4f test %.4f (%.0f samples/s)", variant, record.epoch,
                    record.train_loss, record.test_loss, record.samples_per_second)

    last = out / "last.pt"
    if last.is_file() and load_checkpoint(last)[1].get("digest") != training_digest(config, Path(dataset_folder)):
        # settings or data changed: keep the old run beside the new one instead of resuming it
        aside = out.with_name(f"{out.name}.superseded-{time.strftime('%Y%m%d-%H%M%S')}")
        out.rename(aside)
        logger.warning("%s: checkpoint of other settings or data moved to %s", out, aside)
    result = train_lognet(config, Path(dataset_folder), out, on_epoch=report)
    create_table_artifact([dataclasses.asdict(r) for r in result.records],
                          key=_artifact_key(f"lognet-{config.name}-{variant}-epochs"),
                          description=f"LoGNet {config.name} ({variant}) per-epoch losses")
    atomic_write_text(out / "training.json", json.dumps({
        "device": result.device, "resumed_at_epoch": result.resumed_at_epoch,
        "train_seconds": sum(r.seconds for r in result.records)}, indent=1))
    return str(out)


@task(name="evaluate-lognet", **cached_task_options("lognet-eval", STAGE_VERSIONS["lognet-eval"]))
def evaluate_models(config: TrainingConfig, local: dict[str, str], whole: dict[str, str] | None) -> str:
    """The eval table: LoGNet on local crops, (a) the whole-view network, (b) the analytic sampler.

    ``local`` / ``whole``: ``dataset`` folder, ``model`` folder and the ``digest`` of its checkpoint
    (so a retrained model misses the cache).
    """
    generator = read_manifest(Path(local["dataset"]))["generator"]["config"]
    options = AnnotationOptions(**generator["annotation"])
    rows, curves, splits = {}, {}, {}
    runs = [(LOCAL, local)] + ([("(a) whole view", whole)] if whole else [])
    for method, run in runs:
        splits[method] = split = evaluation_subset(read_split(Path(run["dataset"]), "test"), config.eval_samples,
                                                   config.seed)
        model, _ = load_checkpoint(Path(run["model"]) / "best.pt")
        predictions = predict_lognet(model, split["points"][:, :model.config.num_points])
        outcome = check_validity(Path(run["dataset"]), split, object_frame_poses(split, predictions), options,
                                 config.seed)
        rows[method] = score(split, predictions, outcome)
        curves[method] = read_metrics(Path(run["model"]) / "metrics.csv")
        if method == LOCAL:
            closed = close_predictions(split["points"], split["reference"], predictions, options, config.seed)
            outcome = check_validity(Path(run["dataset"]), split, object_frame_poses(split, closed), options,
                                     config.seed)
            rows[CLOSED] = score(split, closed, outcome)
    split = splits[LOCAL]  # the analytic sampler sees the same local crops
    analytic = predict_analytic(split["points"], split["reference"], options, config.seed)
    outcome = check_validity(Path(local["dataset"]), split, object_frame_poses(split, analytic), options, config.seed)
    rows["(b) analytic antipodal"] = score(split, analytic, outcome)
    budget = _budget(config, local, curves)
    files = write_lognet_report(config.report_path, rows, curves, budget)
    write_provenance(config.report_path, {"training": config})
    write_html_report(config.report_path)  # the folder's page, so that it never shows the last run's figures
    create_table_artifact([{"method": method, **row} for method, row in rows.items()],
                          key=_artifact_key(f"lognet-{config.name}-eval"),
                          description="LoGNet evaluation on the object-level test split")
    return str(files[-1])


def _budget(config: TrainingConfig, local: dict[str, str], curves: dict[str, list[EpochRecord]]) -> str:
    info = json.loads((Path(local["model"]) / "training.json").read_text())
    train_samples = read_manifest(Path(local["dataset"]))["counts"]["train_samples"]
    seconds = {method: sum(r.seconds for r in records) for method, records in curves.items()}
    times = ", ".join(f"{method} {value / 60:.1f} min" for method, value in seconds.items())
    return (f"{config.epochs} epochs x {train_samples} training samples, batch {config.batch_size}, Adam lr "
            f"{config.learning_rate} ({config.schedule}), on {info['device']}; wall time {times}.")
