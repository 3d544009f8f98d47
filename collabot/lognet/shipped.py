"""The LoGNet checkpoint that ships with the package, and how a training run replaces it.

Episodes with ``stages.grasping.source: lognet`` and no ``checkpoint`` use this file, so a user
needs no training first; ``make reproduce`` checks its candidates on Table I's scenes (no episode of
it uses LoGNet candidates). It is
written only by a training config with ``ship_dir`` (``configs/training/ship.yaml``), beside a
``lognet.json`` that says what made it: the commit, the dataset's manifest digest, the training
config and the evaluation's figures.
"""

from __future__ import annotations

import csv
import json
import shutil
import time
from pathlib import Path

from collabot.artifacts import atomic_path, atomic_write_text, file_digest
from collabot.errors import ArtifactError
from collabot.grasping.options import GraspOptions
from collabot.lognet.options import TrainingConfig
from collabot.provenance import code_version, package_versions

WEIGHTS = Path(__file__).parent / "weights"
CHECKPOINT_NAME, PROVENANCE_NAME = "lognet.pt", "lognet.json"
MAX_BYTES = 20 * 2**20  # what a repository should carry


def shipped_checkpoint() -> Path:
    """The packaged checkpoint; ``ArtifactError`` naming it when it is absent."""
    path = WEIGHTS / CHECKPOINT_NAME
    if not path.is_file():
        raise ArtifactError(f"{path}: the packaged LoGNet checkpoint is missing; "
                            "give stages.grasping.checkpoint or run configs/training/ship.yaml")
    return path


def episode_checkpoint(options: GraspOptions) -> Path:
    """The LoGNet checkpoint episodes load: ``options.checkpoint``, or the packaged one."""
    return Path(options.checkpoint) if options.checkpoint else shipped_checkpoint()


def ship_checkpoint(config: TrainingConfig, best: Path, dataset_folder: Path, eval_csv: Path,
                    destination: Path) -> Path:
    """Copy ``best`` to ``destination``/lognet.pt with its provenance beside it; both written atomically.

    Raises:
        ArtifactError: the checkpoint is larger than ``MAX_BYTES``.
    """
    size = best.stat().st_size
    if size > MAX_BYTES:
        raise ArtifactError(f"{best}: {size / 2**20:.1f} MiB, more than the {MAX_BYTES / 2**20:.0f} MiB a "
                            "shipped checkpoint may have; narrow the model")
    destination.mkdir(parents=True, exist_ok=True)
    target = destination / CHECKPOINT_NAME
    with atomic_path(target) as temporary:
        shutil.copyfile(best, temporary)
    with open(eval_csv) as handle:
        metrics = list(csv.DictReader(handle))
    provenance = {
        "checkpoint_sha256": file_digest(target),
        "code_version": code_version(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "dataset": {"folder": Path(dataset_folder).name,
                    "manifest_sha256": file_digest(Path(dataset_folder) / "manifest.json")},
        "training": config.model_dump(mode="json"),
        "evaluation": metrics,
        "packages": {name: version for name, version in package_versions().items() if name in ("torch", "numpy")},
    }
    atomic_write_text(destination / PROVENANCE_NAME, json.dumps(provenance, indent=1, sort_keys=True) + "\n")
    return target
