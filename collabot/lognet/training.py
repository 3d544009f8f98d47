"""LoGNet training: Adam over the train split, test loss every epoch, resumable checkpoints.

The splits are read into memory once (a paper-size train split is about 1.5 GB of float32
points; the lazy ``LocalGraspDataset`` is for users who cannot afford that). Each epoch shuffles
with its own generator seeded from (seed, epoch), so a run resumed from its last checkpoint
ends with the same weights as one that never stopped, and the same config + seed gives the same
model on the CPU.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from collabot.artifacts import atomic_write_text, file_digest
from collabot.data.shards import read_split
from collabot.devices import select_device
from collabot.errors import ConfigError
from collabot.lognet.config import LoGNetConfig
from collabot.lognet.model import LoGNet
from collabot.lognet.options import TrainingConfig
from collabot.lognet.runtime import load_checkpoint, lognet_loss, save_checkpoint


@dataclass(frozen=True)
class EpochRecord:
    """Losses of one epoch (batch means of Eq. 4's terms, unweighted) and its speed."""

    epoch: int
    learning_rate: float
    train_loss: float
    train_approach: float
    train_translation: float
    train_angle: float
    test_loss: float
    test_approach: float
    test_translation: float
    test_angle: float
    seconds: float
    samples_per_second: float


@dataclass(frozen=True)
class TrainingResult:
    """Where the trained model is and how training went."""

    best_checkpoint: Path
    last_checkpoint: Path
    metrics_csv: Path
    records: tuple[EpochRecord, ...]
    resumed_at_epoch: int
    device: str


def training_digest(config: TrainingConfig, dataset_folder: Path) -> str:
    """What a checkpoint must match to be resumed: the optimisation settings and the dataset's manifest."""
    settings = config.model_dump(mode="json", exclude={"name", "output_dir", "report_dir", "device", "threads",
                                                       "eval_samples", "whole_view_baseline", "dataset", "ship_dir"})
    settings["manifest"] = file_digest(Path(dataset_folder) / "manifest.json")
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]


def _learning_rate(config: TrainingConfig, epoch: int) -> float:
    if config.schedule == "constant":
        return config.learning_rate
    return config.learning_rate * 0.5 * (1.0 + math.cos(math.pi * epoch / config.epochs))


def _tensors(split: dict[str, np.ndarray], device: torch.device, points: int) -> tuple[torch.Tensor, ...]:
    """(points, t, v, α) of a split, each crop cut to its first ``points`` points."""
    crops = torch.as_tensor(split["points"][:, :points], dtype=torch.float32, device=device)
    return (crops, *(torch.as_tensor(split[name], dtype=torch.float32, device=device)
                     for name in ("translation", "approach", "angle")))


def rotate_about_optical_axis(points: torch.Tensor, t: torch.Tensor, v: torch.Tensor,
                              generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Crops (B, N, 3) and their t, v (B, 3) turned by random angles about the camera's z axis.

    The camera still looks along +z at the same surface, so the crop is one a camera rolled about
    its axis would see; α is unchanged, since its reference axes (``grasp_frame``) are built from
    v's x and y components and turn with it.
    """
    angle = torch.rand(len(points), generator=generator).to(points.device) * (2 * math.pi)
    c, s = torch.cos(angle), torch.sin(angle)
    zero, one = torch.zeros_like(c), torch.ones_like(c)
    R = torch.stack([torch.stack([c, -s, zero], -1), torch.stack([s, c, zero], -1),
                     torch.stack([zero, zero, one], -1)], -2)  # (B, 3, 3)
    return points @ R.transpose(1, 2), (R @ t[..., None])[..., 0], (R @ v[..., None])[..., 0]


def _loss(config: TrainingConfig, model: LoGNet, points: torch.Tensor, t: torch.Tensor, v: torch.Tensor,
          alpha: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    return lognet_loss(model(points), t, v, alpha, tuple(config.loss_weights), config.wta_relax, config.score_weight)


def _evaluate_loss(config: TrainingConfig, model: LoGNet, data: tuple[torch.Tensor, ...],
                   batch_size: int) -> dict[str, float]:
    model.eval()
    sums = {"loss": 0.0, "approach": 0.0, "translation": 0.0, "angle": 0.0}
    count = len(data[0])
    with torch.no_grad():
        for start in range(0, count, batch_size):
            points, t, v, alpha = (tensor[start:start + batch_size] for tensor in data)
            total, parts = _loss(config, model, points, t, v, alpha)
            sums["loss"] += float(total) * len(points)
            for name, value in parts.items():
                sums[name] += float(value) * len(points)
    return {name: value / count for name, value in sums.items()}


def read_metrics(path: Path) -> list[EpochRecord]:
    """The per-epoch records a training run wrote to ``metrics.csv``."""
    with open(path) as handle:
        return [EpochRecord(**{k: (int(v) if k == "epoch" else float(v)) for k, v in row.items()})
                for row in csv.DictReader(handle)]


def _write_metrics(path: Path, records: list[EpochRecord]) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=[field.name for field in dataclasses.fields(EpochRecord)])
    writer.writeheader()
    for record in records:
        writer.writerow(dataclasses.asdict(record))
    atomic_write_text(path, buffer.getvalue())


def train_lognet(config: TrainingConfig, dataset_folder: Path, out_dir: Path,
                 on_epoch: Callable[[EpochRecord], None] | None = None) -> TrainingResult:
    """Train (or resume training) a LoGNet on ``dataset_folder``; checkpoints and metrics go to ``out_dir``.

    ``last.pt`` is written after every epoch with the optimizer state, so an interrupted run
    continues from the next epoch; ``best.pt`` holds the epoch with the lowest test loss.
    """
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    device = select_device(config.device)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = training_digest(config, dataset_folder)
    train, test = read_split(dataset_folder, "train"), read_split(dataset_folder, "test")
    stored = int(train["points"].shape[1])
    num_points = min(stored, config.points_per_crop or stored)
    train_data, test_data = _tensors(train, device, num_points), _tensors(test, device, num_points)
    net_config = LoGNetConfig.model_validate({**config.model.model_dump(), "num_points": num_points})
    torch.manual_seed(config.seed)
    model = LoGNet(net_config).to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    records: list[EpochRecord] = []
    best_loss, start_epoch = math.inf, 0
    last, best = out_dir / "last.pt", out_dir / "best.pt"
    if last.is_file():
        restored, extra = load_checkpoint(last, device)
        if extra.get("digest") != digest:
            raise ConfigError(f"{last}: checkpoint of other settings or data; choose another output_dir or remove it")
        model.load_state_dict(restored.state_dict())
        optimizer.load_state_dict(extra["optimizer"])
        records = [EpochRecord(**record) for record in extra["records"]]
        best_loss, start_epoch = float(extra["best_loss"]), int(extra["epoch"]) + 1
    resumed_at = start_epoch
    count = len(train_data[0])
    for epoch in range(start_epoch, config.epochs):
        started = time.perf_counter()
        rate = _learning_rate(config, epoch)
        for group in optimizer.param_groups:
            group["lr"] = rate
        order = torch.randperm(count, generator=torch.Generator().manual_seed(config.seed * 100_003 + epoch))
        augmentation = torch.Generator().manual_seed(config.seed * 100_003 + epoch + 50_000)
        model.train()
        sums, seen = np.zeros(4), 0
        for start in range(0, count, config.batch_size):
            index = order[start:start + config.batch_size].to(device)
            points, t, v, alpha = (tensor[index] for tensor in train_data)
            if config.augment_rotation:
                points, t, v = rotate_about_optical_axis(points, t, v, augmentation)
            total, parts = _loss(config, model, points, t, v, alpha)
            optimizer.zero_grad(set_to_none=True)
            total.backward()
            optimizer.step()
            batch = len(index)
            sums += batch * np.array([total.item(), parts["approach"].item(), parts["translation"].item(),
                                      parts["angle"].item()])
            seen += batch
        train_seconds = time.perf_counter() - started
        test_losses = _evaluate_loss(config, model, test_data, max(64, config.batch_size))
        mean = sums / seen
        record = EpochRecord(epoch, rate, *map(float, mean), test_losses["loss"], test_losses["approach"],
                             test_losses["translation"], test_losses["angle"], time.perf_counter() - started,
                             seen / train_seconds)
        records.append(record)
        if record.test_loss < best_loss:
            best_loss = record.test_loss
            save_checkpoint(best, model, net_config, {"epoch": epoch, "digest": digest, "test_loss": best_loss})
        save_checkpoint(last, model, net_config, {
            "epoch": epoch, "digest": digest, "optimizer": optimizer.state_dict(), "best_loss": best_loss,
            "records": [dataclasses.asdict(r) for r in records]})
        _write_metrics(out_dir / "metrics.csv", records)
        if on_epoch is not None:
            on_epoch(record)
    if not best.is_file():  # resumed after the last epoch: nothing left to train
        raise ConfigError(f"{out_dir}: no best.pt beside last.pt; remove the folder to retrain")
    return TrainingResult(best, last, out_dir / "metrics.csv", tuple(records), resumed_at, str(device))
