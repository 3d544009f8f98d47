"""The artifact store stages exchange paths through: a value, built once per run and passed on.

A stage's output is written once as JSON under ``<root>/<stage>/<digest>.json``, where the digest
is the SHA-256 of the file's own bytes, so equal outputs share one file and a path names its
content. Reading one checks its bytes against its name: an artifact edited, truncated or
deleted after it was written is an ``ArtifactError``, never a trusted value; the cache records of
the tasks that wrote such a file are ignored (``tasks.records``), so they compute it again. A
failed stage stores its failure the same way; downstream stages pass it on without computing, so
an episode ends in a result row rather than a crashed run. Binary outputs (images, meshes, h5
files) are blobs named the same way.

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

from collabot.artifacts import atomic_write_bytes, from_jsonable, to_jsonable
from collabot.errors import ArtifactError, StageFailure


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
            record = {"failure": _failure_record(failure)}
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
        return self._write(stage, {"failure": _failure_record(failure), "seconds": 0.0})

    def write_blob(self, stage: str, data: bytes, suffix: str) -> str:
        """Store binary output (png, npz, h5, ply) as ``<root>/<stage>/<digest><suffix>``."""
        path = self.root / stage / f"{_digest(data)}{suffix}"
        if not self.intact(path):
            atomic_write_bytes(path, data)
        return str(path)

    def intact(self, path: str | Path) -> bool:
        """Whether the artifact at ``path`` exists and its bytes still match the digest it is named by."""
        try:
            check_intact(path)
        except ArtifactError:
            return False
        return True

    def holds(self, path: str | Path) -> bool:
        """Whether ``path`` names a file of this store (an input the cache keys on by content)."""
        candidate = Path(path)
        return candidate.is_absolute() and candidate.is_file() and candidate.resolve().is_relative_to(self.root)

    def _write(self, stage: str, record: dict) -> str:
        data = json.dumps(record, sort_keys=True).encode()
        path = self.root / stage / f"{_digest(data)}.json"
        if not self.intact(path):  # absent, or damaged since: (re)written whole
            atomic_write_bytes(path, data)
        return str(path)


DIGEST_CHARS = 20  # an artifact's file name: the first characters of its SHA-256, in hex


def _failure_record(failure: StageFailure) -> dict[str, Any]:
    """What a stored failure keeps: its category, reason and (for planning) the grasp sets tried."""
    record: dict[str, Any] = {"category": failure.category, "reason": failure.reason}
    if failure.attempts:
        record["attempts"] = failure.attempts
    return record


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:DIGEST_CHARS]


def names_artifact(path: str | Path) -> bool:
    """Whether ``path`` has the shape of a stored artifact's path (absolute, named by a digest)."""
    path = Path(path)
    return path.is_absolute() and len(path.stem) == DIGEST_CHARS and all(c in "0123456789abcdef" for c in path.stem)


def check_intact(path: str | Path) -> None:
    """Raise ``ArtifactError`` (naming the file) unless it exists and matches its digest; the file is
    streamed, so a blob of gigabytes is never held in memory."""
    path = Path(path)
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as handle:
            while chunk := handle.read(1 << 22):
                digest.update(chunk)
    except FileNotFoundError:
        raise ArtifactError(f"{path}: artifact not found") from None
    if digest.hexdigest()[:DIGEST_CHARS] != path.stem:
        raise ArtifactError(f"{path}: content does not match its digest (edited or damaged after it was written)")


def verify(path: str | Path) -> bytes:
    """The artifact's bytes, checked against the digest in its file name.

    Raises:
        ArtifactError: naming the file, when it is missing or its content is not what was written.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ArtifactError(f"{path}: artifact not found") from None
    if _digest(data) != path.stem:
        raise ArtifactError(f"{path}: content does not match its digest (edited or damaged after it was written)")
    return data


def load(path: str | Path, cls: Any) -> Loaded:
    """Read an artifact, checked against its digest, decoding its value into ``cls`` (a dataclass or a
    typing hint)."""
    data = verify(path)
    try:
        record = json.loads(data)
    except json.JSONDecodeError as error:
        raise ArtifactError(f"{path}: not valid JSON ({error.msg})") from None
    if "failure" in record:
        stored = record["failure"]
        failure = StageFailure(stored["category"], stored["reason"], attempts=int(stored.get("attempts", 0)))
        return Loaded(None, failure, record["seconds"])
    return Loaded(from_jsonable(cls, record["value"]), None, record["seconds"])
