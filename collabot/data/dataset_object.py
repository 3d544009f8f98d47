"""An object as the dataset pipeline sees it: a normalised mesh file plus what is known of its physics."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from collabot.errors import ArtifactError


@dataclass(frozen=True)
class DatasetObject:
    """One object of a dataset.

    Attributes:
        id: stable id (``<family>-<digest>`` or ``shapenet:<model id>``).
        category: furniture category.
        source: ``procedural:<family>:<digest>`` or the mesh file it was imported from.
        scale: DA² scale applied to the source mesh (1 for procedural objects, built in metres).
        mass_kg: mass when known (procedural objects), else None.
        center_of_mass: (3,) in the mesh frame when known, else None.
        mesh_file: path of the normalised mesh (binary PLY).
    """

    id: str
    category: str
    source: str
    scale: float
    mass_kg: float | None
    center_of_mass: np.ndarray | None
    mesh_file: str


def mesh_bytes(mesh: trimesh.Trimesh) -> bytes:
    """Binary PLY of the mesh (vertices and faces only, so equal meshes give equal bytes)."""
    clean = trimesh.Trimesh(vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces), process=False)
    return clean.export(file_type="ply", encoding="binary")


def load_mesh_file(path: str | Path) -> trimesh.Trimesh:
    """Read a mesh written by ``mesh_bytes``; a missing or unreadable file names itself."""
    try:
        mesh = trimesh.load(path, file_type="ply", force="mesh", process=False)
    except (OSError, ValueError) as error:
        raise ArtifactError(f"{path}: unreadable mesh ({error})") from None
    if len(mesh.faces) == 0:
        raise ArtifactError(f"{path}: mesh has no faces")
    return mesh


def derived_rng(seed: int, *keys: str | int) -> np.random.Generator:
    """A generator for one unit of work, from the dataset seed and stable keys (names hashed by CRC-32).

    Each object, annotation and view draws from its own stream, so a result does not depend on
    which other objects are in the batch or in which order the workers ran.
    """
    words = [seed] + [zlib.crc32(key.encode()) if isinstance(key, str) else int(key) for key in keys]
    return np.random.default_rng(np.random.SeedSequence(words))
