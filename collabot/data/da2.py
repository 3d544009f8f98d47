"""Grasp files in DA²'s HDF5 layout, readable by DA²'s own tools and losslessly by ours.

Layout of a DA² file ``<meshid>_<scale>.h5`` (written by ``scripts/generate_dual_dataset.py`` of
github.com/ymxlzgy/DA2; M dual grasps, each two Dex-Net ``ParallelJawPtGrasp3D``)::

    grasps/transforms      (M, 2, 4, 4)  pose of DA²'s gripper-mesh frame in DA²'s object frame
    grasps/grasp_points    (M, 4, 3)     grasp 0 point1, point2, grasp 1 point1, point2
    grasps/center          (M, 2, 3)     midpoint of the two contacts
    grasps/axis            (M, 2, 3)     unit (point1 − point2) direction
    grasps/angle           (M, 2)        approach angle about the axis [rad]
    grasps/end_points      (M, 2, 2, 3)  jaw tips fully open: center ∓ 0.085/2 · axis
    grasps/qualities/{Force_closure, Dexterity, Torque_optimization}  (M, 1)
    object/file            mesh file name;   object/scale   scalar

Object frame. DA²'s reader (``load_mesh`` in ``DA2_tools/utils.py``) loads ``object/file`` (joined
to its ``--mesh_root``) with trimesh, translates it by minus trimesh's ``centroid`` (the
area-weighted mean of the triangle centroids, not ``center_mass``), then scales it about the
origin by ``object/scale``; it changes no axis, and applies the grasp transforms as stored. Its
generator (``GraspSampler.generate_grasps`` in ``dexnet/grasping/grasp_sampler.py``) samples the
grasps on the mesh after the same two steps, so DA²'s grasps are expressed in that centred frame.
Our grasps are in the frame of the mesh file the dataset writes (procedural objects: origin on
the floor; imported meshes: already centred and scaled by ``normalize_like_da2``). The writer
therefore keeps the mesh file as it is and stores every DA² key translated by minus the mesh's
``centroid`` (``da2_origin``), and stores ``object/scale`` = 1 because that file is already at
its final size (scaling it again would move the contacts off the surface by the scale factor).
So DA²'s ``load_mesh`` on our file gives the mesh with the contacts on its surface.

Gripper frame. Dex-Net's grasp frame (``ParallelJawPtGrasp3D.T_obj_grasp``) is ours: x = approach,
y = axis, origin = contact midpoint. DA² stores instead ``T_obj_grasp · T_mesh_gripper⁻¹``, the
frame of its Robotiq marker (``scripts/grippers/robotiq_85/T_mesh_gripper.tf``): x = closing
axis, y = approach, z = −(ours), origin 0.0675 m behind the contacts along the approach. So
``T_ours = T_da2 · T_MESH_GRIPPER`` and ``T_da2 = T_ours · T_MESH_GRIPPER⁻¹`` (after the shift
above). DA² sets ``axis = (point1 − point2) / |·|`` (``MeshAntipodalGraspSampler.multi_grasp``),
so point1 lies on the +y side: our ``contacts[:, 0]``.

Qualities. ``grasps/qualities`` hold DA²'s own scores, higher is better, computed as DA² does
(``da2_qualities``) from the four contacts in DA²'s object frame; our figures (ω and f_max,
lower is better, and MSV) are not DA²'s and live only under ``collabot/qualities``.

Our group. ``collabot`` (format ``collabot-da2`` v2) keeps the single grasps, normals, pairs and
our figures in our own frame, plus ``da2_origin`` (where DA²'s origin lies in our frame) and the
object's DA² normalisation ``scale``; DA²'s readers ignore it. ``read_da2`` reads it exactly and
falls back to the DA² keys for real DA² files. Version 1 stored the DA² keys in our frame with
our figures as DA²'s qualities; the reader refuses it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from collabot.artifacts import atomic_path
from collabot.data.grasp_set import QUALITY_KEYS, GraspSet
from collabot.errors import ArtifactError, ConfigError

FORMAT_NAME = "collabot-da2"
FORMAT_VERSION = 2

DA2_QUALITY_FIELDS = {
    "force_closure": "Force_closure",
    "dexterity": "Dexterity",
    "torque_optimization": "Torque_optimization",
}
"""Our ``GraspSet.pair_quality`` keys ↔ DA²'s dataset names under ``grasps/qualities``: same names,
different figures. The writer fills DA²'s from ``da2_qualities``; ``read_da2`` reads a real DA²
file's figures into our keys, as there is nothing else to put there."""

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
        grasps: single grasps and pairs in our mesh frame (for a real DA² file: DA²'s centred
            frame), our gripper convention.
        object_file: the mesh file name the grasps belong to (DA²: ``<id>.obj``).
        scale: the object's DA² normalisation scale. For a real DA² file ``object/scale``, to be
            applied to its source mesh after centring; for ours the scale the dataset already
            applied to the mesh in ``object_file`` (1 for procedural objects).
        collabot_format: True when read from our ``collabot`` group. False for a real DA² file:
            then normals are NaN and ``pair_quality`` holds DA²'s own figures (``da2_qualities``),
            which are not our ω, MSV and f_max — different definitions and, for force closure
            and torque, the opposite direction.
        da2_origin: (3,) the origin of DA²'s object frame in the frame of ``grasps``: the mesh's
            ``centroid``; zero for a real DA² file, whose grasps are in DA²'s frame already.
    """

    grasps: GraspSet
    object_file: str
    scale: float
    collabot_format: bool = True
    da2_origin: np.ndarray = field(default_factory=lambda: np.zeros(3))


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


# ------------------------------------------------------------------------------------------ qualities


def _grasp_matrix(points: np.ndarray) -> np.ndarray:
    """(M, 6, 12) grasp matrices [[I I I I], [[p₁]× … [p₄]×]] of (M, 4, 3) point contacts.

    DA²'s ``FCLoss.x_to_G`` (``dexnet/grasping/force_closure_detection.py``): frictionless point
    forces in the object frame, torques about its origin, no torque scaling (so the figures depend
    on the object's size in metres, as DA²'s do).
    """
    x, y, z = np.moveaxis(points, -1, 0)
    zero = np.zeros_like(x)
    cross = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2)
    m, k = points.shape[:2]
    forces = np.broadcast_to(np.tile(np.eye(3), (1, k)), (m, 3, 3 * k))
    torques = cross.transpose(0, 2, 1, 3).reshape(m, 3, 3 * k)  # row r, column 3i + c: [p_i]×[r, c]
    return np.concatenate([forces, torques], axis=1)


def da2_qualities(points: np.ndarray, normals: np.ndarray) -> dict[str, np.ndarray]:
    """DA²'s three dual-grasp scores (higher is better) of (M, 4, 3) contacts in DA²'s object frame.

    Re-derived from ``GraspSampler.generate_grasps`` (``dexnet/grasping/grasp_sampler.py``) and
    ``PointGraspMetrics3D`` (``dexnet/grasping/quality.py``) of github.com/ymxlzgy/DA2, with G the
    grasp matrix of the four contacts (``_grasp_matrix``) and n their inward unit normals:

    - ``Force_closure`` = 1 − ‖G n‖², the net wrench left when every contact pushes with a unit
      force along its normal (``1 − FCLoss.loss_8b``). DA² drops a pair when ‖G n‖² ≥ 1; we keep
      our pairs and give those 0, so the range stays DA²'s [0, 1]. DA² also drops a pair when all
      eigenvalues of G Gᵀ reach 0.01 (``loss_8a`` = 0), i.e. when G is well conditioned: that
      rejects good pairs and plays no part in the score, so it is not reproduced (dual grasps
      rarely meet it: about the line through the two grasps only the jaw widths give a lever
      arm). NaN where a normal is unknown.
    - ``Dexterity`` = 2 σ_min((G Gᵀ)⁻¹ G) = 2 / σ_max(G), in (0, 1] (σ_max ≥ 2: the force rows
      alone give 4 I); the same number as DA²'s, without inverting a near-singular G Gᵀ.
    - ``Torque_optimization`` = 0.5 + 0.5 cos θ, θ the angle between +z and the force part of v,
      the unit wrench the contacts resist with the least force: the eigenvector of
      (G Gᵀ)⁻¹ = G_v G_vᵀ for its smallest eigenvalue, i.e. of G Gᵀ for its largest. DA² takes a
      row of ``np.linalg.eig``'s eigenvector matrix (whose columns are the eigenvectors) and
      LAPACK's arbitrary sign, so its figures scatter over [0, 1]; we take the eigenvector,
      turned to lift (v_z ≥ 0, since v and −v cost the same), so ours lie in [0.5, 1]: 1 when
      that wrench is a vertical lift, 0.5 when it is horizontal or a pure torque. Where the
      largest eigenvalue is repeated (symmetric contacts) v is not unique, in DA² as here.

    Args:
        points: (M, 4, 3) contacts (grasp 0 point1, point2, grasp 1 point1, point2) [m], in the
            frame DA²'s ``load_mesh`` gives the mesh (centroid at the origin, scaled).
        normals: (M, 4, 3) inward unit surface normals at the contacts.

    Returns:
        DA²'s field name → (M,) scores.
    """
    G = _grasp_matrix(np.asarray(points, dtype=float))
    net = G @ np.asarray(normals, dtype=float).reshape(len(G), G.shape[2], 1)
    force_closure = np.clip(1.0 - np.sum(net[..., 0] ** 2, axis=1), 0.0, 1.0)
    dexterity = 2.0 / np.linalg.svd(G, compute_uv=False)[:, 0]
    v = np.linalg.eigh(G @ G.transpose(0, 2, 1))[1][:, :, -1]
    force = np.linalg.norm(v[:, :3], axis=1)
    cos = np.divide(np.abs(v[:, 2]), force, out=np.zeros(len(v)), where=force > 1e-12)
    return {"Force_closure": force_closure, "Dexterity": dexterity, "Torque_optimization": 0.5 + 0.5 * cos}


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


def _check_grasp_set(grasps: GraspSet) -> None:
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


def _da2_keys(grasps: GraspSet, origin: np.ndarray) -> dict[str, np.ndarray]:
    """The ``grasps/...`` datasets of the pairs, in DA²'s object frame (ours shifted by −origin)."""
    pairs = np.asarray(grasps.pairs, dtype=np.int64)
    m = len(pairs)
    T = np.array(grasps.transforms, dtype=float)[pairs]  # (M, 2, 4, 4)
    T[..., :3, 3] -= origin
    contacts = np.asarray(grasps.contacts, dtype=float)[pairs] - origin  # (M, 2, 2, 3)
    center, axis = T[..., :3, 3], T[..., :3, 1]
    half = 0.5 * DA2_OPEN_WIDTH * axis
    points = contacts.reshape(m, 4, 3)
    keys = {
        "grasps/transforms": T @ np.linalg.inv(T_MESH_GRIPPER),
        "grasps/grasp_points": points,
        "grasps/center": center,
        "grasps/axis": axis,
        "grasps/angle": _dexnet_angle(T.reshape(-1, 4, 4)).reshape(m, 2),
        "grasps/end_points": np.stack([center - half, center + half], axis=2),
    }
    normals = np.asarray(grasps.normals, dtype=float)[pairs].reshape(m, 4, 3)
    for name, values in da2_qualities(points, normals).items():
        keys[f"grasps/qualities/{name}"] = values.reshape(m, 1)
    return keys


def write_da2(path: Path, grasps: GraspSet, object_file: str, scale: float, *, mesh_centroid: np.ndarray) -> Path:
    """Write the dual grasps of ``grasps`` as a DA² file, plus our full data under ``collabot/``.

    The DA² keys describe the M pairs in DA²'s object frame with DA²'s quality scores (see the
    module docstring); ``collabot/`` keeps ``grasps`` as given. The file is written to a temporary
    file in the same folder and renamed, so a killed run never leaves a half-written file.

    Args:
        path: destination (conventionally ``da2_filename(mesh_id, scale)``).
        grasps: single grasps, pairs and pair qualities in the frame of the mesh in
            ``object_file`` [m].
        object_file: the mesh file, relative to the folder DA²'s tools take as ``--mesh_root``,
            holding the mesh in the frame of ``grasps`` at its final size.
        scale: the object's DA² normalisation scale, already applied to that mesh (1 for
            procedural objects); kept under ``collabot/`` for ``read_da2``.
        mesh_centroid: (3,) trimesh's ``centroid`` of that mesh, in the frame of ``grasps``: the
            point DA²'s ``load_mesh`` moves to the origin.

    Returns:
        ``path``.

    Raises:
        ArtifactError: ``grasps`` has inconsistent shapes, ``scale`` is not positive or
            ``mesh_centroid`` is not a finite 3-vector.
    """
    path = Path(path)
    _check_grasp_set(grasps)
    if not (np.isfinite(scale) and scale > 0):
        raise ArtifactError(f"{path}: scale must be positive and finite, got {scale}")
    origin = np.asarray(mesh_centroid, dtype=float)
    if origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise ArtifactError(f"{path}: mesh_centroid must be a finite 3-vector, got {mesh_centroid!r}")

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        for key, value in _da2_keys(grasps, origin).items():
            h5[key] = value
        h5["object/file"] = object_file
        h5["object/scale"] = 1.0  # the mesh file is already at its final size
        ours = h5.create_group("collabot")
        ours.attrs["format"] = FORMAT_NAME
        ours.attrs["version"] = FORMAT_VERSION
        ours.attrs["scale"] = float(scale)
        ours.attrs["da2_origin"] = origin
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
        if "collabot" not in h5:
            return Da2File(_read_native(h5, path), object_file, scale, collabot_format=False)
        _check_version(h5["collabot"], path)
        our_scale, origin = _our_frame(h5["collabot"], path)
        return Da2File(_read_ours(h5, path), object_file, our_scale, collabot_format=True, da2_origin=origin)


def _check_version(group: h5py.Group, path: Path) -> None:
    """Refuse another format, a newer version and v1, whose DA² keys DA²'s tools misplace."""
    version = int(group.attrs.get("version", 0))
    if group.attrs.get("format") != FORMAT_NAME or version > FORMAT_VERSION:
        raise ArtifactError(f"{path}: group 'collabot' is format {group.attrs.get('format')!r} v{version}, "
                            f"this reader knows {FORMAT_NAME!r} up to v{FORMAT_VERSION}")
    if version < FORMAT_VERSION:
        raise ArtifactError(f"{path}: {FORMAT_NAME} v{version} file (DA² keys off DA²'s centred frame, our figures "
                            f"as DA²'s qualities); this reader needs v{FORMAT_VERSION}: annotate the object again")


def _our_frame(group: h5py.Group, path: Path) -> tuple[float, np.ndarray]:
    """The object's DA² scale and ``da2_origin`` from our group's attributes."""
    for name in ("scale", "da2_origin"):
        if name not in group.attrs:
            raise ArtifactError(f"{path}: group 'collabot' lacks attribute {name!r}")
    scale, origin = np.asarray(group.attrs["scale"], dtype=float), np.asarray(group.attrs["da2_origin"], dtype=float)
    if scale.shape != () or not np.isfinite(scale) or scale <= 0:
        raise ArtifactError(f"{path}: attribute 'collabot/scale' must be one positive number, got {scale!r}")
    if origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise ArtifactError(f"{path}: attribute 'collabot/da2_origin' must be a finite 3-vector, got {origin!r}")
    return float(scale), origin


def _read_ours(h5: h5py.File, path: Path) -> GraspSet:
    group = h5["collabot"]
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
