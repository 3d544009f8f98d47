"""Meshes of large objects from a local ShapeNet copy (or any folder of meshes), normalised as DA² does.

ShapeNet cannot be downloaded without an account, so the importer reads whatever the user has on
disk and recognises the published layouts:

- ShapeNetCore v2: ``<synset>/<model_id>/models/model_normalized.obj``
- ShapeNetCore v1: ``<synset>/<model_id>/model.obj``
- ShapeNetSem: ``models-OBJ/models/<id>.obj`` (categories from ``metadata.csv`` beside ``models-OBJ``)
- any other ``.obj`` / ``.ply`` / ``.stl`` / ``.off`` file, taken as ``<id>.<ext>`` (a flat folder)

Broken meshes are common in ShapeNet (empty groups, NaN vertices, lines saved as faces), so every
mesh is checked and a bad one is skipped with its reason instead of stopping the import.
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from collabot.errors import ArtifactError, ConfigError

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off")

SYNSET_NAMES: dict[str, str] = {
    "02747177": "trash_bin",
    "02801938": "basket",
    "02808440": "bathtub",
    "02818832": "bed",
    "02828884": "bench",
    "02871439": "bookshelf",
    "02933112": "cabinet",
    "03001627": "chair",
    "03207941": "dishwasher",
    "03211117": "display",
    "03337140": "file_cabinet",
    "03636649": "lamp",
    "03691459": "loudspeaker",
    "03761084": "microwave",
    "03928116": "piano",
    "03991062": "flowerpot",
    "04004475": "printer",
    "04256520": "sofa",
    "04330267": "stove",
    "04379243": "table",
    "04554684": "washer",
}
"""ShapeNetCore (WordNet) synset id → category, for the furniture-like classes a robot team carries."""

DA2_SCALE_THRESHOLD = 1.0
"""[m] (mesh units) DA² rescales a mesh only when its largest bounding-box side exceeds this."""
DA2_SIDE_RANGE = (0.6, 1.0)
"""[m] after rescaling, DA²'s largest bounding-box side is drawn uniformly from this range."""

_SYNSET = re.compile(r"^n?0*(\d{1,8})$")
_CATEGORY_NAMES = frozenset(SYNSET_NAMES.values())


class InvalidMeshError(ArtifactError):
    """A mesh file cannot be used: ``reason`` says why (load failure, empty, NaN, degenerate...)."""

    def __init__(self, path: Path, reason: str) -> None:
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{path}: {reason}")


@dataclass(frozen=True)
class MeshSource:
    """One mesh file found on disk.

    Attributes:
        id: ``shapenet:<model_id>`` (the file stem for ShapeNetSem and flat folders).
        path: the mesh file.
        category: e.g. ``"table"``; ``"unknown"`` when the layout does not say.
        layout: ``"core_v2"``, ``"core_v1"``, ``"sem"`` or ``"flat"``.
    """

    id: str
    path: Path
    category: str
    layout: str = "flat"


@dataclass(frozen=True)
class ImportedMesh:
    """A valid mesh in DA²'s normalised frame: area-weighted centroid at 0, scaled by ``scale``."""

    id: str
    category: str
    mesh: trimesh.Trimesh
    scale: float
    path: Path


@dataclass(frozen=True)
class ImportReport:
    """What an import produced: the usable meshes and every file left out, with its reason."""

    objects: list[ImportedMesh] = field(default_factory=list)
    skipped: list[tuple[Path, str]] = field(default_factory=list)


def synset_category(synset: str) -> str:
    """Category name of a ShapeNet synset id (``"04379243"``, or ShapeNetSem's ``"n4379243"``)."""
    match = _SYNSET.match(synset.strip())
    if match is None:
        return "unknown"
    return SYNSET_NAMES.get(match.group(1).zfill(8), "unknown")


def find_meshes(root: Path) -> list[MeshSource]:
    """Every mesh under ``root``, with its id and category from the ShapeNet layout it sits in.

    Ids are not made unique here: ShapeNetCore lists a few models under two synsets, and the
    importer decides which copy to keep (the first in path order) and reports the other.

    Args:
        root: a ShapeNetCore v1/v2 folder (or one synset folder of it), a ShapeNetSem folder, or
            any folder of mesh files.

    Returns:
        Sources sorted by path, so the same folder always gives the same order.

    Raises:
        ConfigError: ``root`` does not exist or is not a folder.
    """
    root = Path(root)
    if not root.is_dir():
        raise ConfigError("mesh folder not found", file=str(root))
    metadata: dict[Path, dict[str, str]] = {}
    sources = []
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in sorted(files):
            path = Path(folder) / name
            if name.startswith(".") or path.suffix.lower() not in MESH_SUFFIXES:
                continue
            sources.append(_classify(path, metadata))
    return sources


def _classify(path: Path, metadata: dict[Path, dict[str, str]]) -> MeshSource:
    parent = path.parent
    if path.name == "model_normalized.obj" and parent.name == "models":
        model = parent.parent
        return MeshSource(f"shapenet:{model.name}", path, synset_category(model.parent.name), "core_v2")
    if path.name == "model.obj":
        return MeshSource(f"shapenet:{parent.name}", path, synset_category(parent.parent.name), "core_v1")
    if parent.name == "models" and parent.parent.name == "models-OBJ":
        table = _sem_metadata(parent.parent.parent, metadata)
        return MeshSource(f"shapenet:{path.stem}", path, table.get(path.stem, "unknown"), "sem")
    category = _sem_metadata(parent, metadata).get(path.stem, "unknown")
    if category == "unknown":
        # a folder named after the class: either its synset id or the category name itself
        category = parent.name if parent.name in _CATEGORY_NAMES else synset_category(parent.name)
    return MeshSource(f"shapenet:{path.stem}", path, category, "flat")


def _sem_metadata(folder: Path, cache: dict[Path, dict[str, str]]) -> dict[str, str]:
    """model id → category from a ShapeNetSem ``metadata.csv`` in ``folder`` (empty if none).

    Rows name the model as ``fullId = wss.<id>`` with a WordNet ``wnsynset`` and a comma list in
    ``category``; the synset wins when our table knows it, else the first public category name.
    """
    if folder in cache:
        return cache[folder]
    table: dict[str, str] = {}
    file = folder / "metadata.csv"
    if file.is_file():
        try:
            with file.open(newline="", encoding="utf-8", errors="replace") as handle:
                for row in csv.DictReader(handle):
                    model_id = (row.get("fullId") or "").split(".")[-1]
                    if not model_id:
                        continue
                    category = synset_category(row.get("wnsynset") or "")
                    if category == "unknown":
                        names = [c for c in (row.get("category") or "").split(",") if c and not c.startswith("_")]
                        category = names[0].lower() if names else "unknown"
                    table[model_id] = category
        except (OSError, csv.Error):
            table = {}  # an unreadable metadata file only costs the categories, not the meshes
    cache[folder] = table
    return table


def load_mesh(source: MeshSource | Path) -> trimesh.Trimesh:
    """Load one mesh as a single ``Trimesh`` (a multi-part scene is concatenated) and check it.

    The file is read without trimesh's processing, so NaN vertices and degenerate faces are seen
    as they are on disk; vertices are merged only once the mesh has passed the checks.

    Raises:
        InvalidMeshError: the file cannot be loaded or the mesh is unusable; ``reason`` says which
            check failed (load failure, empty, non-finite vertices, fewer than 4 faces, all faces
            degenerate, zero extent, zero surface area).
    """
    path = Path(source.path if isinstance(source, MeshSource) else source)
    try:
        mesh = trimesh.load(path, force="mesh", process=False, skip_materials=True)
    except Exception as error:  # trimesh raises many types for malformed files
        raise InvalidMeshError(path, f"load failed: {type(error).__name__}: {error}") from None
    if not isinstance(mesh, trimesh.Trimesh):
        raise InvalidMeshError(path, f"load failed: got {type(mesh).__name__}, not a triangle mesh")
    check_mesh(mesh, path)
    mesh.process(validate=False)
    return mesh


def check_mesh(mesh: trimesh.Trimesh, path: Path | str = "<mesh>") -> None:
    """Raise ``InvalidMeshError`` with the first reason ``mesh`` cannot be grasped or simulated."""
    vertices = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces)
    if len(vertices) == 0 or len(faces) == 0:
        raise InvalidMeshError(path, f"empty mesh ({len(vertices)} vertices, {len(faces)} faces)")
    if not np.all(np.isfinite(vertices)):
        bad = int(np.sum(~np.all(np.isfinite(vertices), axis=1)))
        raise InvalidMeshError(path, f"non-finite vertices ({bad} of {len(vertices)})")
    if len(faces) < 4:
        raise InvalidMeshError(path, f"fewer than 4 faces ({len(faces)}): cannot enclose a volume")
    extents = vertices.max(axis=0) - vertices.min(axis=0)
    # a face is degenerate when its area is negligible at the mesh's own size (units vary by file)
    tolerance = 1e-12 * max(float(extents.max()), 1e-300) ** 2
    areas = np.asarray(mesh.area_faces, dtype=float)
    if not np.any(areas > tolerance):
        raise InvalidMeshError(path, f"all {len(faces)} faces degenerate (zero area)")
    if np.any(extents <= 1e-9 * extents.max()):
        raise InvalidMeshError(path, f"bounding box has a zero extent {extents.tolist()}: a flat sheet")
    area = float(areas.sum())
    if not np.isfinite(area) or area <= tolerance:
        raise InvalidMeshError(path, f"zero surface area ({area})")


def da2_scale(mesh: trimesh.Trimesh, rng: np.random.Generator) -> float:
    """DA²'s random scale: 1 unless the largest bounding-box side exceeds 1, then side ~ U[0.6, 1.0].

    Source: ``MeshAntipodalGraspSampler.generate_grasps`` in ``dexnet/grasping/grasp_sampler.py`` of
    github.com/ymxlzgy/DA2: with ``L`` the largest side of ``mesh.bounds`` in the file's units, the
    scale is 1 when ``L <= 1`` and ``uniform(0.6 / L, 1 / L)`` otherwise. DA² draws from Python's
    global ``random``; we draw from ``rng`` (same distribution, reproducible per seed).
    """
    largest = float(np.max(mesh.extents))
    if largest <= DA2_SCALE_THRESHOLD:
        return 1.0
    low, high = DA2_SIDE_RANGE
    return float(rng.uniform(low / largest, high / largest))


def normalize_like_da2(
    mesh: trimesh.Trimesh, rng: np.random.Generator | None = None, *, scale: float | None = None
) -> tuple[trimesh.Trimesh, float]:
    """Put ``mesh`` in the frame DA²'s grasps are expressed in: centroid at the origin, then scaled.

    DA² (``generate_grasps`` in ``dexnet/grasping/grasp_sampler.py``; its reader ``load_mesh`` in
    ``DA2_tools/utils.py`` does the same) translates by minus trimesh's area-weighted ``centroid``
    and then scales about the origin, so the centroid stays at 0. The grasp files store the scale
    (``object/scale``), which ``scale=`` reproduces exactly; ``rng`` draws a new one (``da2_scale``).

    Args:
        mesh: the mesh in its file's units; it is not modified.
        rng: draws the scale when ``scale`` is not given.
        scale: use this scale instead of drawing one (e.g. from a DA² file).

    Returns:
        (normalised copy, scale applied).

    Raises:
        ConfigError: neither or both of ``rng`` and ``scale`` are given, or ``scale`` is not positive.
    """
    if (rng is None) == (scale is None):
        raise ConfigError("give exactly one of rng or scale", field="scale")
    if scale is None:
        scale = da2_scale(mesh, rng)
    if not (np.isfinite(scale) and scale > 0):
        raise ConfigError(f"must be a positive finite number, got {scale}", field="scale")
    out = mesh.copy()
    out.apply_translation(-np.asarray(mesh.centroid, dtype=float))
    out.apply_scale(float(scale))
    return out, float(scale)


def import_meshes(root: Path, rng: np.random.Generator, limit: int | None = None) -> ImportReport:
    """Find, check and DA²-normalise the meshes under ``root``.

    Broken files and duplicate ids are recorded in ``skipped`` and never stop the import; the
    scale of each object is drawn from ``rng`` in path order, so a seed fixes every scale.

    Args:
        root: folder to search (see ``find_meshes``).
        rng: source of the DA² scales.
        limit: stop after this many objects have been imported (skipped files do not count).

    Raises:
        ConfigError: ``root`` is missing, or ``limit`` is negative.
    """
    if limit is not None and limit < 0:
        raise ConfigError(f"must be >= 0, got {limit}", field="limit")
    report = ImportReport()
    seen: dict[str, Path] = {}
    for source in find_meshes(root):
        if limit is not None and len(report.objects) >= limit:
            break
        if source.id in seen:
            report.skipped.append((source.path, f"duplicate id {source.id} (kept {seen[source.id]})"))
            continue
        try:
            mesh = load_mesh(source)
        except InvalidMeshError as error:
            report.skipped.append((source.path, error.reason))
            continue
        seen[source.id] = source.path
        normalised, scale = normalize_like_da2(mesh, rng)
        report.objects.append(ImportedMesh(source.id, source.category, normalised, scale, source.path))
    return report
