"""One view's local samples as an ``.npz`` file (the unit the dataset flow caches and assembles)."""

from __future__ import annotations

import dataclasses
import io
import zipfile
from pathlib import Path

import numpy as np

from collabot.artifacts import atomic_write_bytes
from collabot.data.local_samples import ViewSamples
from collabot.errors import ArtifactError

_SCALARS = ("view_points", "visible_grasps")


def view_samples_bytes(samples: ViewSamples) -> bytes:
    """The samples as uncompressed npz bytes.

    ``np.savez`` stamps each member with the current time; members here carry a fixed date, so
    equal arrays give equal bytes and the file's digest (the cache key downstream) is stable.
    """
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for field in dataclasses.fields(samples):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asarray(getattr(samples, field.name)), allow_pickle=False)
            archive.writestr(zipfile.ZipInfo(f"{field.name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), member.getvalue())
    return buffer.getvalue()


def write_view_samples(path: Path, samples: ViewSamples) -> Path:
    return atomic_write_bytes(path, view_samples_bytes(samples))


def read_view_samples(path: Path) -> ViewSamples:
    """Read a view file; a missing or truncated file names itself in the error."""
    try:
        with np.load(path, allow_pickle=False) as data:
            values = {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError) as error:
        raise ArtifactError(f"{path}: unreadable view samples ({error})") from None
    names = {field.name for field in dataclasses.fields(ViewSamples)}
    if set(values) != names:
        raise ArtifactError(f"{path}: view samples lack {sorted(names - set(values))}")
    for name in _SCALARS:
        values[name] = int(values[name])
    return ViewSamples(**values)
