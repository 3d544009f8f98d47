"""Where Prefect keeps the cache records of our tasks, and how it locks them.

A cache record says "this key's result is that artifact path". Prefect trusts whatever file sits
under the key: a pickle there is unpickled (code runs), a record whose artifact was edited or
deleted since is replayed. Every cached task keeps its records' metadata in ``CheckedRecords`` (the
cache policy's key storage), which reads a record only when it is JSON, its result (which Prefect
keeps in the flow's result storage) is JSON, and every artifact it names still matches its digest.
A record that fails is read as absent, with one warning, so its task computes again and writes a
fresh record over it: a damaged cache repairs itself in every flow, on every runner, and nothing
stored there is ever executed. Records are written atomically, so a run killed mid-write leaves
the old record or none.

``RecordLocks`` serialises two runs computing the same key (Prefect's SERIALIZABLE isolation): the
second waits for the first's record instead of computing it again. Lock files and record metadata
sit beside the running task's results (``<results>/locks``, ``<results>/records``), so runs sharing
a cluster's result storage share them; a lock left by a process of this host that no longer exists
(a run killed with ``kill -9``) is broken.
"""

from __future__ import annotations

import json
import logging
import os
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from prefect.context import TaskRunContext
from prefect.filesystems import LocalFileSystem
from prefect.locking.filesystem import FileSystemLockManager
from prefect.settings import PREFECT_RESULTS_LOCAL_STORAGE_PATH

from collabot.artifacts import atomic_write_bytes
from collabot.errors import ArtifactError
from collabot.store import check_intact, names_artifact

log = logging.getLogger(__name__)
SERIALIZER = "json"  # the only serializer a record may name
# ...with Prefect's own settings, exactly: the JSON serializer imports whatever ``object_decoder`` and
# ``jsonlib`` a record names, so a record naming others would run their code
_SERIALIZER_FIELDS = {"type": "json", "jsonlib": "json", "dumps_kwargs": {}, "loads_kwargs": {},
                      "object_encoder": "prefect.serializers.prefect_json_object_encoder",
                      "object_decoder": "prefect.serializers.prefect_json_object_decoder"}
_TYPED = ("__class__", "__exc_type__")  # keys Prefect's decoder turns into imports of the type they name


class CheckedRecords(LocalFileSystem):
    """Record metadata storage that refuses records which are not JSON or name damaged artifacts.

    ``basepath`` None means ``records/`` in the running task's result folder, found when a record is
    accessed rather than when the task is defined, so one policy serves every run and storage.
    """

    _block_type_name = "Collabot Checked Records"

    def _resolve_path(self, path: str | None) -> Path:
        if self.basepath:
            return super()._resolve_path(path)
        base = results_folder() / "records"
        return base if path is None else base / path

    async def aread_path(self, path: str) -> bytes:
        return _checked(path, _read(self._resolve_path(path)))

    def read_path(self, path: str, _sync: bool | None = None) -> bytes:  # Prefect passes _sync=True
        return _checked(path, _read(self._resolve_path(path)))

    async def awrite_path(self, path: str, content: bytes) -> str:
        return str(atomic_write_bytes(self._resolve_path(path), content))

    def write_path(self, path: str, content: bytes, _sync: bool | None = None) -> str:
        return str(atomic_write_bytes(self._resolve_path(path), content))


def results_folder() -> Path:
    """The running task's result folder (its flow's ``result_storage``, else Prefect's local default)."""
    context = TaskRunContext.get()
    storage = context.result_store.result_storage if context is not None and context.result_store else None
    if isinstance(storage, LocalFileSystem) and storage.basepath:
        return Path(storage.basepath).expanduser().resolve()
    return Path(PREFECT_RESULTS_LOCAL_STORAGE_PATH.value()).expanduser().resolve()


def _read(path: Path) -> bytes:
    if not path.is_file():
        raise ValueError(f"Path {path} does not exist.")  # Prefect's wording: read as "no record"
    return path.read_bytes()


def _checked(key: str, content: bytes) -> bytes:
    """``content`` (a record's metadata) if the record is JSON throughout and its artifacts are intact;
    else ValueError, which Prefect reads as "no record", after one warning."""
    try:
        metadata = json.loads(content)
        serializer = metadata["serializer"]
        result_file = Path(metadata["storage_key"])
    except (ValueError, KeyError, TypeError):
        return _refuse(key, "not a JSON cache record")
    if serializer != _SERIALIZER_FIELDS:
        return _refuse(key, f"written with the serializer {serializer!r}; only Prefect's plain JSON one is read")
    try:
        result = json.loads(result_file.read_bytes())
    except (OSError, ValueError) as error:
        return _refuse(key, f"its result {result_file} is unreadable or not JSON ({type(error).__name__})")
    if _typed(result):
        return _refuse(key, f"its result {result_file} names Python types to import")
    for path in _artifact_paths(result):
        try:
            check_intact(path)
        except ArtifactError as error:
            return _refuse(key, f"{error}")
    return content


def _refuse(key: str, why: str) -> bytes:
    log.warning("cache record %s ignored (%s); its task runs again", key[:12], why)
    raise ValueError(f"cache record {key}: {why}")


def _typed(value: Any) -> bool:
    """Whether any object in the JSON ``value`` carries a type for Prefect's decoder to import."""
    return any(isinstance(node, dict) and any(key in node for key in _TYPED) for node in _nodes(value))


def _artifact_paths(value: Any) -> list[str]:
    """The content-addressed artifact paths in a task's result (a path, or lists and dicts of them)."""
    return [node for node in _nodes(value) if isinstance(node, str) and names_artifact(node)]


def _nodes(value: Any) -> Iterator[Any]:
    """``value`` and everything inside it (JSON: lists, dicts' values)."""
    yield value
    items = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
    for item in items:
        yield from _nodes(item)


class RecordLocks(FileSystemLockManager):
    """File locks on cache keys, kept in ``locks/`` beside the running task's records.

    Prefect's file locks never expire unless given a hold timeout, and a transaction's holder is a
    random id, so a run killed while computing would block every later run of that key; here each
    holder is stored with its host and process id, and a lock whose holder was a process of this
    host that is gone counts as released. A lock file caught half-written by another process counts as
    held (Prefect's own reader fails on it).
    """

    def __init__(self) -> None:
        super().__init__(Path("."))

    @property
    def lock_files_directory(self) -> Path:
        return results_folder() / "locks"

    @lock_files_directory.setter
    def lock_files_directory(self, _: Path) -> None:  # chosen per task run, not at construction
        pass

    def acquire_lock(self, key: str, holder: str, acquire_timeout: float | None = None,
                     hold_timeout: float | None = None) -> bool:
        return super().acquire_lock(key, _owned(holder), acquire_timeout, hold_timeout)

    async def aacquire_lock(self, key: str, holder: str, acquire_timeout: float | None = None,
                            hold_timeout: float | None = None) -> bool:
        return await super().aacquire_lock(key, _owned(holder), acquire_timeout, hold_timeout)

    def is_lock_holder(self, key: str, holder: str) -> bool:
        return super().is_lock_holder(key, _owned(holder))

    def release_lock(self, key: str, holder: str) -> None:
        """Release, or nothing when ``holder`` no longer holds it: an eagerly committed record is
        released once by its task and again by the enclosing transaction's commit."""
        if self.is_lock_holder(key, holder):
            super().release_lock(key, _owned(holder))

    def _get_lock_info(self, key: str, use_cache: bool = True):
        try:
            info = super()._get_lock_info(key, use_cache=use_cache)
        except ValueError:  # created, not yet written by its holder
            return {"holder": "", "expiration": None, "path": self._lock_path_for_key(key)}
        if info is not None and _holder_gone(info["holder"]):
            Path(info["path"]).unlink(missing_ok=True)
            self._locks.pop(key, None)
            log.warning("lock on %s left by %s, which is gone: broken", key[:12], info["holder"])
            return None
        return info

    async def _aget_lock_info(self, key: str, use_cache: bool = True):
        return self._get_lock_info(key, use_cache=use_cache)

    def __reduce__(self):  # its state is chosen per call, so a worker rebuilds it empty
        return (type(self), ())


def _owned(holder: str) -> str:
    """``holder`` (a transaction's random id) prefixed with this host and process, once: what makes a
    lock left by a killed process recognisable as such."""
    prefix = f"{socket.gethostname()}:{os.getpid()}:"
    return holder if holder.startswith(prefix) else prefix + holder


def _holder_gone(holder: str) -> bool:
    """Whether ``holder`` (``host:pid:id``, see ``_owned``) names a process of this host that has exited."""
    host, _, rest = holder.partition(":")
    pid = rest.partition(":")[0]
    if host != socket.gethostname() or not pid.isdigit():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False
