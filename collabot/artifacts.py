"""Atomic, content-digested artifact files and a JSON codec for the library's dataclasses.

Stages exchange small JSON files rather than Python objects, so an orchestrator can cache on
file digests and a killed run never leaves a half-written file that a later run would trust
(every write goes to a temporary file in the same folder, then ``os.replace``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import tempfile
import types
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from collabot.errors import ArtifactError

T = TypeVar("T")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer (h5py, torch.save, ...) that needs a file name.

    On a clean exit the file is synced and renamed onto ``path``; on an exception it is removed,
    so ``path`` only ever holds a complete file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would leave reports readable by their writer only
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder + rename)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: Path, text: str) -> Path:
    """Write UTF-8 text atomically."""
    return atomic_write_bytes(path, text.encode())


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as handle:
            while chunk := handle.read(1 << 22):  # streamed: shards can be gigabytes
                digest.update(chunk)
        return digest.hexdigest()
    except FileNotFoundError:
        raise ArtifactError(f"{path}: artifact not found") from None


def to_jsonable(value: Any) -> Any:
    """Convert dataclasses, numpy arrays and scalars into plain JSON values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    return value


def from_jsonable(cls: type[T], data: Any) -> T:
    """Rebuild a value of type ``cls`` from ``to_jsonable`` output, guided by type hints."""
    return _decode(cls, data)


def _decode(hint: Any, data: Any) -> Any:
    if data is None:
        return None
    origin = typing.get_origin(hint)
    if hint is np.ndarray:
        return np.asarray(data, dtype=float)
    if dataclasses.is_dataclass(hint):
        hints = typing.get_type_hints(hint)
        return hint(**{f.name: _decode(hints[f.name], data[f.name]) for f in dataclasses.fields(hint) if f.init})
    if origin in (typing.Union, types.UnionType):
        options = [arg for arg in typing.get_args(hint) if arg is not type(None)]
        return _decode(options[0], data)
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_decode(args[0], item) for item in data)
        return tuple(_decode(arg, item) for arg, item in zip(args, data, strict=True))
    if origin is list:
        (arg,) = typing.get_args(hint)
        return [_decode(arg, item) for item in data]
    if origin is dict:
        _, arg = typing.get_args(hint)
        return {k: _decode(arg, v) for k, v in data.items()}
    return data


def read_json(path: Path, cls: type[T] | None = None) -> T | Any:
    """Read a JSON artifact, optionally decoding it into ``cls``."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ArtifactError(f"{path}: artifact not found") from None
    except json.JSONDecodeError as error:
        raise ArtifactError(f"{path}: not valid JSON ({error.msg})") from None
    return from_jsonable(cls, data) if cls is not None else data
