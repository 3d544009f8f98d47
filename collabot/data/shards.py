"""Sharded local-sample storage with a manifest, checksums and the object-level split.

Layout of ``datasets/<name>/`` (documented in ``datasets/README.md``)::

    manifest.json              counts, objects, skipped objects and why, shards + SHA-256, config
    shards/<split>-00000.h5    local samples, ``shard_size`` rows each
    grasps/<object>_<scale>.h5 DA²-layout grasp annotations
    meshes/<object>.ply        the normalised meshes the grasps refer to

The folder is assembled next to its final place and swapped in with renames, so a killed run
leaves either the old dataset or the new one, never a mixture.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from collabot.artifacts import atomic_path, atomic_write_text, file_digest
from collabot.data.local_samples import ViewSamples
from collabot.errors import ArtifactError, ConfigError

FORMAT_VERSION = 1
SHARD_FIELDS = ("points", "translation", "approach", "angle", "width", "reference", "grasp_index", "crop_size")
INDEX_FIELDS = ("object_index", "view", "T_cam_obj")  # per-row provenance written beside the samples


@dataclass(frozen=True)
class ObjectEntry:
    """One object of the dataset with its files (relative to the dataset folder) and views."""

    id: str
    category: str
    source: str
    scale: float
    mesh_file: str
    grasps_file: str
    num_grasps: int
    views: tuple[ViewSamples, ...]


def split_objects(object_ids: Sequence[str], train_fraction: float, seed: int) -> dict[str, list[str]]:
    """Deterministic object-level split: order ids by SHA-256 of (seed, id), the first share is train.

    Depends only on the ids and the seed, so adding an object never moves another one across splits
    unless the rounding of the train count changes.
    """
    ranked = sorted(set(object_ids), key=lambda item: hashlib.sha256(f"{seed}:{item}".encode()).hexdigest())
    cut = round(train_fraction * len(ranked))
    if len(ranked) >= 2:
        cut = min(max(cut, 1), len(ranked) - 1)
    return {"train": sorted(ranked[:cut]), "test": sorted(ranked[cut:])}


def _write_shard(path: Path, rows: list[tuple[int, int, ViewSamples]]) -> int:
    """Write the views' samples (object index, view index, samples) to one h5 shard; returns the row count."""
    arrays = {name: np.concatenate([getattr(view, name) for _, _, view in rows]) for name in SHARD_FIELDS}
    counts = [len(view) for _, _, view in rows]
    arrays["object_index"] = np.repeat([obj for obj, _, _ in rows], counts).astype(np.int64)
    arrays["view"] = np.repeat([view_index for _, view_index, _ in rows], counts).astype(np.int64)
    arrays["T_cam_obj"] = np.repeat(np.stack([view.T_cam_obj for _, _, view in rows]), counts, axis=0)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as handle:
        handle.attrs["format_version"] = FORMAT_VERSION
        for name, value in arrays.items():
            dtype = np.float32 if value.dtype.kind == "f" else value.dtype
            handle.create_dataset(name, data=value.astype(dtype))
    return int(sum(counts))


def _shard_rows(objects: Sequence[ObjectEntry], indices: list[int], shard_size: int):
    """Group (object, view) samples into shards of at most ``shard_size`` rows, never splitting a view."""
    shard, size = [], 0
    for obj in indices:
        for view_index, view in enumerate(objects[obj].views):
            if len(view) == 0:
                continue
            if shard and size + len(view) > shard_size:
                yield shard
                shard, size = [], 0
            shard.append((obj, view_index, view))
            size += len(view)
    if shard:
        yield shard


def write_dataset(folder: Path, objects: Sequence[ObjectEntry], files: dict[str, Path], skipped: list[dict],
                  train_fraction: float, seed: int, shard_size: int, generator: dict) -> Path:
    """Assemble the dataset folder from per-object results; returns the manifest path.

    Args:
        folder: the final dataset folder (replaced as a whole).
        objects: every object that produced grasps, in a deterministic order.
        files: dataset-relative path → source file to copy in (meshes, DA² files).
        skipped: objects left out, each ``{"object": ..., "stage": ..., "reason": ...}``.
        generator: the generator config and code version, recorded in the manifest.
    """
    folder = Path(folder)
    staging = folder.with_name(f".{folder.name}.staging")
    shutil.rmtree(staging, ignore_errors=True)
    (staging / "shards").mkdir(parents=True)
    for relative, source in sorted(files.items()):
        target = staging / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)
    split = split_objects([obj.id for obj in objects], train_fraction, seed)
    split_of = {object_id: name for name, ids in split.items() for object_id in ids}
    shards = []
    for name in ("train", "test"):
        indices = [i for i, obj in enumerate(objects) if split_of[obj.id] == name]
        for number, rows in enumerate(_shard_rows(objects, indices, shard_size)):
            path = staging / "shards" / f"{name}-{number:05d}.h5"
            count = _write_shard(path, rows)
            shards.append({"file": f"shards/{path.name}", "split": name, "samples": count,
                           "sha256": file_digest(path)})
    entries = [{
        "id": obj.id, "category": obj.category, "source": obj.source, "scale": obj.scale, "split": split_of[obj.id],
        "mesh_file": obj.mesh_file, "grasps_file": obj.grasps_file, "grasps": obj.num_grasps,
        "samples": int(sum(len(view) for view in obj.views)),
        "samples_per_view": [len(view) for view in obj.views],
        "visible_grasps_per_view": [view.visible_grasps for view in obj.views],
    } for obj in objects]
    counts = {
        "objects": len(objects), "skipped": len(skipped), "views": int(sum(len(obj.views) for obj in objects)),
        "samples": int(sum(entry["samples"] for entry in entries)),
        **{f"{name}_samples": sum(shard["samples"] for shard in shards if shard["split"] == name)
           for name in ("train", "test")},
        **{f"{name}_objects": len(ids) for name, ids in split.items()},
    }
    manifest = {"format_version": FORMAT_VERSION, "counts": counts, "objects": entries, "skipped": skipped,
                "shards": shards, "split": split, "generator": generator}
    atomic_write_text(staging / "manifest.json", json.dumps(manifest, indent=1, sort_keys=True))
    _swap_in(staging, folder)
    return folder / "manifest.json"


def _swap_in(staging: Path, folder: Path) -> None:
    retired = folder.with_name(f".{folder.name}.retired")
    shutil.rmtree(retired, ignore_errors=True)
    if folder.exists():
        os.replace(folder, retired)
    os.replace(staging, folder)
    shutil.rmtree(retired, ignore_errors=True)


def read_manifest(folder: Path) -> dict:
    """The dataset's manifest; a missing or malformed one is an error naming the file."""
    path = Path(folder) / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no dataset manifest (run `collabot run configs/datasets/<name>.yaml`)") from None
    except json.JSONDecodeError as error:
        raise ArtifactError(f"{path}: malformed manifest ({error.msg})") from None
    if manifest.get("format_version") != FORMAT_VERSION:
        raise ArtifactError(f"{path}: format_version {manifest.get('format_version')} != {FORMAT_VERSION}")
    return manifest


def verify_shards(folder: Path, manifest: dict, split: str | None = None) -> None:
    """Check every shard's SHA-256 against the manifest; the first mismatch raises naming the shard."""
    for shard in manifest["shards"]:
        if split is not None and shard["split"] != split:
            continue
        path = Path(folder) / shard["file"]
        if not path.is_file():
            raise ArtifactError(f"{path}: shard listed in the manifest is missing")
        if file_digest(path) != shard["sha256"]:
            raise ArtifactError(f"{path}: checksum mismatch (corrupted or modified shard)")


def read_split(folder: Path, split: str) -> dict[str, np.ndarray]:
    """Every sample of a split as arrays, each shard dataset concatenated (checksums verified first)."""
    manifest = read_manifest(folder)
    verify_shards(folder, manifest, split)
    parts: dict[str, list[np.ndarray]] = {name: [] for name in SHARD_FIELDS + INDEX_FIELDS}
    for shard in manifest["shards"]:
        if shard["split"] != split:
            continue
        with h5py.File(Path(folder) / shard["file"], "r") as handle:
            for name in parts:
                parts[name].append(handle[name][...])
    if not parts["points"]:
        raise ConfigError(f"{folder}: the dataset has no {split} samples")
    return {name: np.concatenate(values) for name, values in parts.items()}
