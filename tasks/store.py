"""The artifact store the tasks exchange paths through, and the cache policy keyed on it.

A stage's output is written once as JSON under ``<store>/<stage>/<digest>.json``, where the
digest is the SHA-256 of the file's own bytes, so equal outputs share one file and a path names
its content. A failed stage stores its failure the same way; downstream stages pass it on
without computing, so an episode ends in a result row rather than a crashed flow.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from prefect.cache_policies import CachePolicy
from prefect.context import TaskRunContext
from pydantic import BaseModel

from collabot.artifacts import atomic_write_bytes, file_digest, from_jsonable, read_json, to_jsonable
from collabot.errors import StageFailure
from collabot.store import ArtifactStore

T = TypeVar("T")


def store_root() -> Path:
    """Folder of the artifact store (``COLLABOT_ARTIFACTS``, default ``.state/artifacts``)."""
    return Path(os.environ.get("COLLABOT_ARTIFACTS", ".state/artifacts")).resolve()


@dataclass(frozen=True)
class Loaded:
    """An artifact read back: its value, or the failure that replaced it, and the stage's wall time."""

    value: Any
    failure: StageFailure | None
    seconds: float


def run_stage(stage: str, fn: Callable[[], Any]) -> str:
    """Run ``fn`` and store its output (or its StageFailure) as a content-addressed artifact."""
    started = time.perf_counter()
    try:
        record = {"value": to_jsonable(fn())}
    except StageFailure as failure:
        record = {"failure": {"category": failure.category, "reason": failure.reason}}
    record["seconds"] = time.perf_counter() - started
    return _write(stage, record)


def pass_failure(stage: str, *inputs: Loaded) -> str | None:
    """If an upstream artifact holds a failure, store it again for ``stage`` and return its path."""
    for item in inputs:
        if item.failure is not None:
            failure = {"category": item.failure.category, "reason": item.failure.reason}
            return _write(stage, {"failure": failure, "seconds": 0.0})
    return None


def load(path: str, cls: Any) -> Loaded:
    """Read an artifact, decoding its value into ``cls`` (a dataclass or a typing hint)."""
    record = read_json(Path(path))
    if "failure" in record:
        failure = StageFailure(record["failure"]["category"], record["failure"]["reason"])
        return Loaded(None, failure, record["seconds"])
    return Loaded(from_jsonable(cls, record["value"]), None, record["seconds"])


def write_blob(stage: str, data: bytes, suffix: str) -> str:
    """Store binary output (npz, h5, ply) content-addressed as ``<store>/<stage>/<digest><suffix>``."""
    path = store_root() / stage / f"{hashlib.sha256(data).hexdigest()[:20]}{suffix}"
    if not path.exists():
        atomic_write_bytes(path, data)
    return str(path)


def _write(stage: str, record: dict) -> str:
    data = json.dumps(record, sort_keys=True).encode()
    path = store_root() / stage / f"{hashlib.sha256(data).hexdigest()[:20]}.json"
    if not path.exists():
        atomic_write_bytes(path, data)
    return str(path)


@dataclass
class StageCache(CachePolicy):
    """Cache key = stage name + stage code version + canonical inputs.

    Pydantic configs enter as their JSON dump, artifact paths as the digest of the file they name
    (not the path string, so a rebuilt store with equal content still hits), and plain values as
    JSON. The artifact store itself (a task's ``store`` input) is not part of the key: where the
    store lives does not change what a stage computes. Nothing large is hashed: stages exchange
    paths, not arrays.
    """

    stage: str = ""
    version: str = "1"

    def compute_key(self, task_ctx: TaskRunContext, inputs: dict[str, Any], flow_parameters: dict[str, Any],
                    **kwargs: Any) -> str | None:
        store = inputs.get("store")
        store = store if isinstance(store, ArtifactStore) else ArtifactStore(store_root())
        canonical = {name: _canonical(value, store) for name, value in sorted(inputs.items()) if name != "store"}
        text = json.dumps({"stage": self.stage, "version": self.version, "inputs": canonical}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def _canonical(value: Any, store: ArtifactStore) -> Any:
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, str) and store.holds(value):
        return {"artifact": file_digest(Path(value))}
    if isinstance(value, dict):
        return {str(key): _canonical(item, store) for key, item in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [_canonical(item, store) for item in value]
    return value
