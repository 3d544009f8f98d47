"""A torch ``Dataset`` over the sharded local samples, reading shards lazily.

Shards are opened on first use in each process (h5py handles must not cross a fork), so the
dataset works with ``DataLoader(num_workers > 0)``. Checksums are verified once at construction.
"""

from __future__ import annotations

import bisect
import os
from pathlib import Path

import h5py
import numpy as np
import torch
from torch.utils.data import Dataset

from collabot.data.shards import read_manifest, verify_shards
from collabot.errors import ArtifactError

TARGET_FIELDS = ("translation", "approach", "angle", "width")
META_FIELDS = ("object_index", "view", "grasp_index", "reference", "T_cam_obj")


class LocalGraspDataset(Dataset):
    """Samples of one split: ``points`` (n, 3), targets t, v, α, width, and their provenance.

    Args:
        folder: the dataset folder (``datasets/<name>``).
        split: ``"train"`` or ``"test"``.
        verify: check each shard's SHA-256 against the manifest (a corrupted shard raises).
    """

    def __init__(self, folder: Path | str, split: str = "train", verify: bool = True):
        if split not in ("train", "test"):
            raise ArtifactError(f"split must be 'train' or 'test', not {split!r}")
        self.folder = Path(folder)
        self.manifest = read_manifest(self.folder)
        if verify:
            verify_shards(self.folder, self.manifest, split)
        self.shards = [shard for shard in self.manifest["shards"] if shard["split"] == split]
        self.offsets = np.cumsum([0] + [shard["samples"] for shard in self.shards]).tolist()
        self._handles: dict[int, h5py.File] = {}
        self._pid = os.getpid()

    def __len__(self) -> int:
        return self.offsets[-1]

    def _handle(self, shard: int) -> h5py.File:
        if os.getpid() != self._pid:  # a DataLoader worker: never reuse the parent's handles
            self._handles, self._pid = {}, os.getpid()
        if shard not in self._handles:
            self._handles[shard] = h5py.File(self.folder / self.shards[shard]["file"], "r")
        return self._handles[shard]

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        if not 0 <= index < len(self):
            raise IndexError(index)
        shard = bisect.bisect_right(self.offsets, index) - 1
        row = index - self.offsets[shard]
        handle = self._handle(shard)
        item = {"points": torch.from_numpy(handle["points"][row].astype(np.float32))}
        for name in TARGET_FIELDS + META_FIELDS:
            item[name] = torch.as_tensor(handle[name][row])
        return item

    def object_ids(self) -> list[str]:
        """Object ids in manifest order (``object_index`` refers to this list)."""
        return [entry["id"] for entry in self.manifest["objects"]]

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_handles"] = {}
        return state
