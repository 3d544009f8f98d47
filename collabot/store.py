"""The artifact store stages exchange paths through: a value, built once per run and passed on.

A stage's output is written once as JSON under ``<root>/<stage>/<digest>.json``, where the digest
is the SHA-256 of the file's own bytes, so equal outputs share one file and a path names its
content. A failed stage stores its failure the same way; downstream stages pass it on without
computing, so an episode ends in a result row rather than a crashed run. Binary outputs (images,
meshes, h5 files) are blobs named the same way.

The store is an explicit value rather than process state: the flow that builds it hands it to
every task, so a worker in another process (or on another machine of a cluster) writes where the
flow reads, whatever that worker's environment says.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from collabot.artifacts import atomic_write_bytes, from_jsonable, read_json, to_jsonable
from collabot.errors import StageFailure


@dataclass(frozen=True)
class Loaded:
    """An artifact read back: its value, or the failure that replaced it, and the stage's wall time."""

    value: Any
    failure: StageFailure | None
    seconds: float


@dataclass(frozen=True)
class ArtifactStore:
    """A content-addressed folder of stage outputs (``root`` is made absolute on construction)."""

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root).resolve())

    def run(self, stage: str, fn: Callable[[], Any]) -> str:
        """Run ``fn`` and store its output (or its StageFailure) as the artifact of ``stage``."""
        started = time.perf_counter()
        try:
            record = {"value": to_jsonable(fn())}
        except StageFailure as failure:
            record = {"failure": {"category": failure.category, "reason": failure.reason}}
        record["seconds"] = time.perf_counter() - started
        return self._write(stage, record)

    def pass_failure(self, stage: str, *inputs: Loaded) -> str | None:
        """If an upstream artifact holds a failure, store it again for ``stage`` and return its path."""
        for item in inputs:
            if item.failure is not None:
                return self.store_failure(stage, item.failure)
        return None

    def store_failure(self, stage: str, failure: StageFailure) -> str:
        """``failure`` as the artifact of ``stage`` (it took no time: nothing was computed)."""
        return self._write(stage, {"failure": {"category": failure.category, "reason": failure.reason},
                                   "seconds": 0.0})

    def write_blob(self, stage: str, data: bytes, suffix: str) -> str:
        """Store binary output (png, npz, h5, ply) as ``<root>/<stage>/<digest><suffix>``."""
        path = self.root / stage / f"{hashlib.sha256(data).hexdigest()[:20]}{suffix}"
        if not path.exists():
            atomic_write_bytes(path, data)
        return str(path)

    def holds(self, path: str | Path) -> bool:
        """Whether ``path`` names a file of this store (an input the cache keys on by content)."""
        candidate = Path(path)
        return candidate.is_absolute() and candidate.is_file() and candidate.resolve().is_relative_to(self.root)

    def _write(self, stage: str, record: dict) -> str:
        data = json.dumps(record, sort_keys=True).encode()
        path = self.root / stage / f"{hashlib.sha256(data).hexdigest()[:20]}.json"
        if not path.exists():
            atomic_write_bytes(path, data)
        return str(path)


def load(path: str | Path, cls: Any) -> Loaded:
    """Read an artifact, decoding its value into ``cls`` (a dataclass or a typing hint)."""
    record = read_json(Path(path))
    if "failure" in record:
        failure = StageFailure(record["failure"]["category"], record["failure"]["reason"])
        return Loaded(None, failure, record["seconds"])
    return Loaded(from_jsonable(cls, record["value"]), None, record["seconds"])
