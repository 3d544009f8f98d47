"""The cache policy of every stage task: a key from the stage, its version and its inputs' content.

Stages exchange small content-addressed artifact files (``collabot.store``), so a key hashes the
digests of the files a task reads rather than their paths, and a rebuilt store with equal content
still hits.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prefect.cache_policies import CachePolicy
from prefect.context import TaskRunContext
from pydantic import BaseModel

from collabot.artifacts import file_digest
from collabot.store import ArtifactStore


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

    def compute_key(self, task_ctx: TaskRunContext, inputs: dict[str, Any], flow_parameters: dict[str, Any],
                    **kwargs: Any) -> str | None:
        store = inputs.get("store")
        canonical = {name: _canonical(value, store) for name, value in sorted(inputs.items()) if name != "store"}
        text = json.dumps({"stage": self.stage, "version": self.version, "inputs": canonical}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def _canonical(value: Any, store: ArtifactStore | None) -> Any:
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, str) and store is not None and store.holds(value):
        return {"artifact": file_digest(Path(value))}
    if isinstance(value, dict):
        return {str(key): _canonical(item, store) for key, item in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [_canonical(item, store) for item in value]
    return value
