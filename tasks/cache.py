"""The cache policy of every stage task: a key from the stage, its version and its inputs' content.

Stages exchange small content-addressed artifact files (``collabot.store``), so a key hashes the
digests of the files a task reads rather than their paths, and a rebuilt store with equal content
still hits. Two runs that reach the same key at once compute it once: the key is locked while it is
computed (SERIALIZABLE isolation, ``tasks.records.RecordLocks``) and the second reads the first's
record. ``cached_task_options`` are the task options every cached task shares: this policy, results
persisted as JSON (never pickles) in ``tasks.records.CheckedRecords``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from prefect.cache_policies import CachePolicy
from prefect.context import TaskRunContext
from prefect.filesystems import WritableFileSystem
from prefect.locking.protocol import LockManager
from pydantic import BaseModel

from collabot.artifacts import file_digest
from collabot.store import ArtifactStore
from tasks.records import SERIALIZER, CheckedRecords, RecordLocks


@dataclass
class StageCache(CachePolicy):
    """Cache key = stage name + stage code version + canonical inputs.

    Pydantic configs enter as their JSON dump, files of the task's artifact store (its ``store``
    input) as their digest, and plain values as JSON. The store itself is not part of the key:
    where it lives does not change what a stage computes. Nothing large is hashed: stages exchange
    paths, not arrays.
    """

    stage: str = ""
    version: str = "1"
    key_storage: WritableFileSystem | str | Path | None = field(default_factory=CheckedRecords)
    isolation_level: Literal["READ_COMMITTED", "SERIALIZABLE"] | None = "SERIALIZABLE"
    lock_manager: LockManager | None = field(default_factory=RecordLocks)

    def compute_key(self, task_ctx: TaskRunContext, inputs: dict[str, Any], flow_parameters: dict[str, Any],
                    **kwargs: Any) -> str | None:
        store = inputs.get("store")
        keyed = {name: canonical(value, store) for name, value in sorted(inputs.items()) if name != "store"}
        text = json.dumps({"stage": self.stage, "version": self.version, "inputs": keyed}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def cached_task_options(stage: str, version: str) -> dict[str, Any]:
    """The options of a cached task of ``stage`` at code ``version``: key policy, locks, JSON records."""
    return {"cache_policy": StageCache(stage=stage, version=version), "persist_result": True,
            "result_serializer": SERIALIZER}


def canonical(value: Any, store: ArtifactStore | None) -> Any:
    """``value`` as the JSON a key hashes: configs dumped, ``store``'s files by digest, containers
    element by element."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, str) and store is not None and store.holds(value):
        return {"artifact": file_digest(Path(value))}
    if isinstance(value, dict):
        return {str(key): canonical(item, store) for key, item in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [canonical(item, store) for item in value]
    return value
