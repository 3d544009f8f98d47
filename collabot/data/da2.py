"""Grasp files in DA²'s HDF5 layout, readable by DA²'s own tools and losslessly by ours.

Layout of a DA² file ``<meshid>_<scale>.h5`` (written by ``scripts/generate_dual_dataset.py`` of
github.com/ymxlzgy/DA2; M dual grasps, each two Dex-Net ``ParallelJawPtGrasp3D``)::

    grasps/transforms      (M, 2, 4, 4)  pose of DA²'s gripper-mesh frame in the object frame
    grasps/grasp_points    (M, 4, 3)     grasp 0 point1, point2, grasp 1 point1, point2
    grasps/center          (M, 2, 3)     midpoint of the two contacts
    grasps/axis            (M, 2, 3)     unit (point1 − point2) direction
    grasps/angle           (M, 2)        approach angle about the axis [rad]
    grasps/end_points      (M, 2, 2, 3)  jaw tips fully open: center ∓ 0.085/2 · axis
    grasps/qualities/{Force_closure, Dexterity, Torque_optimization}  (M, 1)
    object/file            mesh file name;   object/scale   scalar

Frames. Dex-Net's grasp frame (``ParallelJawPtGrasp3D.T_obj_grasp``) is ours: x = approach,
y = axis, origin = contact midpoint. DA² stores instead ``T_obj_grasp · T_mesh_gripper⁻¹``, the
frame of its Robotiq marker (``scripts/grippers/robotiq_85/T_mesh_gripper.tf``): x = closing
axis, y = approach, z = −(ours), origin 0.0675 m behind the contacts along the approach. So
``T_ours = T_da2 · T_MESH_GRIPPER`` and ``T_da2 = T_ours · T_MESH_GRIPPER⁻¹``. DA² sets
``axis = (point1 − point2) / |·|`` (``MeshAntipodalGraspSampler.multi_grasp``), so point1 lies on
the +y side: our ``contacts[:, 0]``.

Our files add a ``collabot`` group (the single grasps, normals and our quality figures) that
DA²'s readers ignore; ``read_da2`` prefers it and falls back to the DA² keys for real DA² files.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from collabot.artifacts import atomic_path
from collabot.data.grasp_set import QUALITY_KEYS, GraspSet
from collabot.errors import ArtifactError, ConfigError

FORMAT_NAME = "collabot-da2"
FORMAT_VERSION = 1

DA2_QUALITY_FIELDS = {
    "force_closure": "Force_closure",
    "dexterity": "Dexterity",
    "torque_optimization": "Torque_optimization",
}
"""Our ``GraspSet.pair_quality`` keys → DA²'s dataset names under ``grasps/qualities``."""

DA2_OPEN_WIDTH = 0.085
"""[m] ``max_width`` of DA²'s ``robotiq_85`` gripper (``params.json``): the span of ``end_points``."""

T_MESH_GRIPPER = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0675],
        [0.0, 0.0, -1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
"""Our (= Dex-Net grasp) frame expressed in DA²'s gripper-mesh frame, from DA²'s
``scripts/grippers/robotiq_85/T_mesh_gripper.tf`` (T_grasp_gripper is the identity there)."""

_NAME = re.compile(r"^(?P<mesh_id>.+)_(?P<scale>[0-9.eE+-]+)\.h5$")


@dataclass(frozen=True)
class Da2File:
    """The content of one grasp file.

    Attributes:
        grasps: single grasps and pairs in the normalised mesh frame, our gripper convention.
        object_file: the mesh file name the grasps belong to (DA²: ``<id>.obj``).
        scale: scale applied after centring the mesh (see ``normalize_like_da2``).
        collabot_format: True when read from our ``collabot`` group. False for a real DA² file:
            then normals are NaN and ``pair_quality`` holds DA²'s own figures (1 − their force
            closure score, their Dexterity and Torque_optimization), which are not our ω, MSV and
            f_max — different definitions and, for force closure, the opposite direction.
    """

    grasps: GraspSet
    object_file: str
    scale: float
    collabot_format: bool = True


@dataclass(frozen=True)
class Da2Name:
    """Mesh id and scale parsed from a ``<meshid>_<scale>.h5`` file name."""

    mesh_id: str
    scale: float


def da2_filename(mesh_id: str, scale: float) -> str:
    """``<meshid>_<scale>.h5``, DA²'s naming (``'{}'.format(scale)``, i.e. the float's repr)."""
    return f"{mesh_id}_{float(scale)!r}.h5"


def parse_da2_name(path: Path | str) -> Da2Name:
    """Mesh id and scale from a DA² file name; ``ArtifactError`` when the name has another form."""
    match = _NAME.match(Path(path).name)
    if match is not None:
        try:
            return Da2Name(match["mesh_id"], float(match["scale"]))
        except ValueError:
            pass
    raise ArtifactError(f"{path}: not a DA² grasp file name (expected <meshid>_<scale>.h5)")


def find_da2_files(root: Path) -> list[Path]:
    """The ``<meshid>_<scale>.h5`` files directly in ``root``, sorted; other files are ignored.

    Raises:
        ConfigError: ``root`` is not a folder.
    """
    root = Path(root)
    if not root.is_dir():
        raise ConfigError("DA² grasp folder not found", file=str(root))
    found = []
    for path in sorted(root.glob("*.h5")):
        try:
            parse_da2_name(path)
        except ArtifactError:
            continue
        found.append(path)
    return found


# ---------------------------------------------------------------------------------------------- write


def _dexnet_angle(transforms: np.ndarray) -> np.ndarray:
    """(K,) Dex-Net approach angles of (K, 4, 4) grasps in our frame.

    Dex-Net builds the unrotated frame from the axis y alone: x₀ ∝ (y₁, −y₀, 0) (or (1, 0, 0) when
    y is vertical), z₀ = x₀ × y, then turns the approach to x = cos θ · x₀ + sin θ · z₀
    (``ParallelJawPtGrasp3D.unrotated_full_axis`` / ``rotated_full_axis``).
    """
    x, y = transforms[:, :3, 0], transforms[:, :3, 1]
    x0 = np.stack([y[:, 1], -y[:, 0], np.zeros(len(y))], axis=1)
    norm = np.linalg.norm(x0, axis=1)
    x0[norm == 0] = (1.0, 0.0, 0.0)
    x0 /= np.where(norm == 0, 1.0, norm)[:, None]
    z0 = np.cross(x0, y)
    return np.arctan2(np.sum(x * z0, axis=1), np.sum(x * x0, axis=1))


def _check_grasp_set(grasps: GraspSet) -> int:
    n = len(grasps.widths)
    expected = {"transforms": (n, 4, 4), "contacts": (n, 2, 3), "normals": (n, 2, 3), "widths": (n,)}
    for name, shape in expected.items():
        if np.shape(getattr(grasps, name)) != shape:
            raise ArtifactError(f"GraspSet.{name}: shape {np.shape(getattr(grasps, name))}, expected {shape}")
    pairs = np.asarray(grasps.pairs)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ArtifactError(f"GraspSet.pairs: shape {pairs.shape}, expected (M, 2)")
    if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
        raise ArtifactError(f"GraspSet.pairs: indices outside [0, {n})")
    for key, values in grasps.pair_quality.items():
        if "/" in key or not key:
            raise ArtifactError(f"GraspSet.pair_quality: key {key!r} cannot be an HDF5 name")
        if np.shape(values) != (len(pairs),):
            raise ArtifactError(f"GraspSet.pair_quality[{key!r}]: shape {np.shape(values)}, expected ({len(pairs)},)")
    return len(pairs)


def write_da2(path: Path, grasps: GraspSet, object_file: str, scale: float) -> Path:
    """Write the dual grasps of ``grasps`` as a DA² file, plus our full data under ``collabot/``.

    The DA² keys are filled for the M pairs from our single grasps (see the module docstring for
    the frame change); DA²'s quality fields receive our figures of the same name (NaN when
    ``pair_quality`` lacks one), because DA²'s published definitions are defective (NOTES.md) and
    the fields are kept for file compatibility only. The file is written to a temporary file in
    the same folder and renamed, so a killed run never leaves a half-written file.

    Args:
        path: destination (conventionally ``da2_filename(mesh_id, scale)``).
        grasps: single grasps, pairs and pair qualities in the normalised mesh frame [m].
        object_file: mesh file name stored in ``object/file``.
        scale: the normalisation scale stored in ``object/scale``.

    Returns:
        ``path``.

    Raises:
        ArtifactError: ``grasps`` has inconsistent shapes or ``scale`` is not positive.
    """
    path = Path(path)
    m = _check_grasp_set(grasps)
    if not (np.isfinite(scale) and scale > 0):
        raise ArtifactError(f"{path}: object/scale must be positive and finite, got {scale}")
    pairs = np.asarray(grasps.pairs, dtype=np.int64)
    T = np.asarray(grasps.transforms, dtype=float)[pairs]  # (M, 2, 4, 4), our frame
    contacts = np.asarray(grasps.contacts, dtype=float)[pairs]  # (M, 2, 2, 3)
    center, axis = T[..., :3, 3], T[..., :3, 1]
    half = 0.5 * DA2_OPEN_WIDTH * axis
    da2 = {
        "grasps/transforms": T @ np.linalg.inv(T_MESH_GRIPPER),
        "grasps/grasp_points": contacts.reshape(m, 4, 3),
        "grasps/center": center,
        "grasps/axis": axis,
        "grasps/angle": _dexnet_angle(T.reshape(-1, 4, 4)).reshape(m, 2),
        "grasps/end_points": np.stack([center - half, center + half], axis=2),
    }
    for key, field_name in DA2_QUALITY_FIELDS.items():
        values = grasps.pair_quality.get(key, np.full(m, np.nan))
        da2[f"grasps/qualities/{field_name}"] = np.asarray(values, dtype=float).reshape(m, 1)

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        for key, value in da2.items():
            h5[key] = value
        h5["object/file"] = object_file
        h5["object/scale"] = float(scale)
        ours = h5.create_group("collabot")
        ours.attrs["format"] = FORMAT_NAME
        ours.attrs["version"] = FORMAT_VERSION
        for name in ("transforms", "contacts", "normals", "widths", "pairs"):
            ours[name] = np.asarray(getattr(grasps, name))
        qualities = ours.create_group("qualities")
        for key, values in grasps.pair_quality.items():
            qualities[key] = np.asarray(values)
    return path


# ----------------------------------------------------------------------------------------------- read


def _dataset(h5: h5py.File, path: Path, key: str) -> np.ndarray:
    if key not in h5 or not isinstance(h5[key], h5py.Dataset):
        raise ArtifactError(f"{path}: missing key {key!r}")
    return h5[key][()]


def _shaped(h5: h5py.File, path: Path, key: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """The dataset ``key``, checked against ``shape`` (None = any length); empty lists pass as (0, ...)."""
    value = np.asarray(_dataset(h5, path, key))
    if value.size == 0 and shape[0] in (None, 0):
        return value.reshape((0, *[s or 0 for s in shape[1:]]))
    if value.ndim != len(shape) or any(s is not None and s != v for s, v in zip(shape, value.shape, strict=True)):
        wanted = "(" + ", ".join("M" if s is None else str(s) for s in shape) + ")"
        raise ArtifactError(f"{path}: key {key!r} has shape {value.shape}, expected {wanted}")
    return value


def _object(h5: h5py.File, path: Path) -> tuple[str, float]:
    raw = _dataset(h5, path, "object/file")
    object_file = raw.decode() if isinstance(raw, bytes) else str(raw)
    scale = np.asarray(_dataset(h5, path, "object/scale"))
    if scale.size != 1 or not np.isfinite(scale.item()) or scale.item() <= 0:
        raise ArtifactError(f"{path}: key 'object/scale' must be one positive number, got {scale!r}")
    return object_file, float(scale.item())


def read_da2(path: Path) -> Da2File:
    """Read a grasp file written by ``write_da2`` (exactly) or by DA² itself (rebuilt from pairs).

    For a real DA² file the single grasps are the 2M grasps of the pairs with exact duplicates
    merged (DA² pairs every single grasp with many others), in order of first appearance; their
    contacts come from ``grasp_points``, widths from the contact distance and normals are NaN.

    Raises:
        ArtifactError: the file is missing or not HDF5, or a key is missing or has the wrong shape
            (the message names the file and the key).
    """
    path = Path(path)
    if not path.is_file():
        raise ArtifactError(f"{path}: grasp file not found")
    try:
        h5 = h5py.File(path, "r")
    except OSError as error:
        raise ArtifactError(f"{path}: not a readable HDF5 file ({error})") from None
    with h5:
        object_file, scale = _object(h5, path)
        if "collabot" in h5:
            return Da2File(_read_ours(h5, path), object_file, scale, collabot_format=True)
        return Da2File(_read_native(h5, path), object_file, scale, collabot_format=False)


def _read_ours(h5: h5py.File, path: Path) -> GraspSet:
    group = h5["collabot"]
    version = int(group.attrs.get("version", 0))
    if group.attrs.get("format") != FORMAT_NAME or version > FORMAT_VERSION:
        raise ArtifactError(f"{path}: group 'collabot' is format {group.attrs.get('format')!r} v{version}, "
                            f"this reader knows {FORMAT_NAME!r} up to v{FORMAT_VERSION}")
    widths = _shaped(h5, path, "collabot/widths", (None,))
    n = len(widths)
    transforms = _shaped(h5, path, "collabot/transforms", (n, 4, 4))
    contacts = _shaped(h5, path, "collabot/contacts", (n, 2, 3))
    normals = _shaped(h5, path, "collabot/normals", (n, 2, 3))
    pairs = _shaped(h5, path, "collabot/pairs", (None, 2))
    if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
        raise ArtifactError(f"{path}: key 'collabot/pairs' indexes outside the {n} grasps")
    quality_group = group.get("qualities")
    pair_quality = {}
    for key in sorted(quality_group or ()):
        pair_quality[key] = _shaped(h5, path, f"collabot/qualities/{key}", (len(pairs),))
    return GraspSet(transforms, contacts, normals, widths, pairs, pair_quality)


def _read_native(h5: h5py.File, path: Path) -> GraspSet:
    T_da2 = _shaped(h5, path, "grasps/transforms", (None, 2, 4, 4)).astype(float)
    m = len(T_da2)
    points = _shaped(h5, path, "grasps/grasp_points", (m, 4, 3)).astype(float)
    qualities = {}
    for key, field_name in DA2_QUALITY_FIELDS.items():
        name = f"grasps/qualities/{field_name}"
        values = np.asarray(_dataset(h5, path, name), dtype=float)
        if values.size == m == 0:
            values = values.reshape(0)
        elif values.shape not in ((m, 1), (m,)):
            raise ArtifactError(f"{path}: key {name!r} has shape {values.shape}, expected ({m}, 1)")
        qualities[key] = values.reshape(m)
    for name, value in (("grasps/transforms", T_da2), ("grasps/grasp_points", points)):
        if not np.all(np.isfinite(value)):
            raise ArtifactError(f"{path}: key {name!r} holds non-finite values")

    singles_da2 = T_da2.reshape(2 * m, 4, 4)
    contacts = points.reshape(2 * m, 2, 3)
    keys = np.concatenate([singles_da2.reshape(2 * m, 16), contacts.reshape(2 * m, 6)], axis=1)
    if m:
        _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    else:
        first, inverse = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    order = np.argsort(first)  # unique rows in order of first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keep = first[order]
    transforms = singles_da2[keep] @ T_MESH_GRIPPER
    kept_contacts = contacts[keep]
    return GraspSet(
        transforms=transforms,
        contacts=kept_contacts,
        normals=np.full_like(kept_contacts, np.nan),
        widths=np.linalg.norm(kept_contacts[:, 0] - kept_contacts[:, 1], axis=1),
        pairs=rank[np.asarray(inverse).reshape(-1)].reshape(m, 2).astype(np.int64),
        pair_quality={key: qualities[key] for key in QUALITY_KEYS if key in qualities},
    )
