"""DA²-layout grasp files: lossless round trip, real DA² files (pairs only), named errors, file names.

DA²'s loader conventions and quality scores on real annotated objects: ``test_da2_conventions.py``.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from collabot.data.da2 import (
    DA2_QUALITY_FIELDS,
    FORMAT_VERSION,
    T_MESH_GRIPPER,
    da2_filename,
    da2_qualities,
    find_da2_files,
    parse_da2_name,
    read_da2,
    write_da2,
)
from collabot.data.grasp_set import QUALITY_KEYS, GraspSet
from collabot.errors import ArtifactError, ConfigError

# DA²'s scripts/grippers/robotiq_85/T_mesh_gripper.tf, as autolab_core reads it: translation, then rotation rows.
_TF_TRANSLATION = np.array([0.0, 0.0675, 0.0])
_TF_ROTATION = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_CENTROID = np.array([0.02, -0.05, 0.61])  # a floor-origin mesh's centroid: DA²'s origin in our frame


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _grasp_set(rng: np.random.Generator, n: int = 6, m: int = 5) -> GraspSet:
    transforms = np.tile(np.eye(4), (n, 1, 1))
    widths = rng.uniform(0.01, 0.08, n)
    for i in range(n):
        transforms[i, :3, :3] = _random_rotation(rng)
        transforms[i, :3, 3] = rng.uniform(-0.5, 0.5, 3)
    y = transforms[:, :3, 1]
    centers = transforms[:, :3, 3]
    contacts = np.stack([centers + 0.5 * widths[:, None] * y, centers - 0.5 * widths[:, None] * y], axis=1)
    normals = rng.normal(size=(n, 2, 3))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    pairs = np.array([[0, 1], [0, 2], [3, 4], [5, 1], [2, 3]])[:m]
    quality = {key: rng.random(m) for key in QUALITY_KEYS}
    return GraspSet(transforms, contacts, normals, widths, pairs, quality)


def test_round_trip_keeps_every_array(tmp_path):
    grasps = _grasp_set(np.random.default_rng(0))
    path = write_da2(tmp_path / da2_filename("abc123", 0.8125), grasps, "abc123.obj", 0.8125, mesh_centroid=_CENTROID)
    back = read_da2(path)
    assert back.collabot_format and back.object_file == "abc123.obj" and back.scale == 0.8125
    np.testing.assert_array_equal(back.da2_origin, _CENTROID)
    for name in ("transforms", "contacts", "normals", "widths", "pairs"):
        a, b = getattr(grasps, name), getattr(back.grasps, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert back.grasps.pair_quality.keys() == grasps.pair_quality.keys()
    for key, values in grasps.pair_quality.items():
        assert np.array_equal(values, back.grasps.pair_quality[key])
    assert not list(tmp_path.glob(".*.tmp"))  # the temporary file was renamed away


def test_written_file_has_da2_keys_in_da2_frame(tmp_path):
    grasps = _grasp_set(np.random.default_rng(1))
    path = write_da2(tmp_path / "g_0.5.h5", grasps, "g.ply", 0.5, mesh_centroid=_CENTROID)
    with h5py.File(path, "r") as h5:
        m = len(grasps.pairs)
        shapes = {
            "grasps/transforms": (m, 2, 4, 4), "grasps/grasp_points": (m, 4, 3), "grasps/center": (m, 2, 3),
            "grasps/axis": (m, 2, 3), "grasps/angle": (m, 2), "grasps/end_points": (m, 2, 2, 3),
            "grasps/qualities/Force_closure": (m, 1), "grasps/qualities/Dexterity": (m, 1),
            "grasps/qualities/Torque_optimization": (m, 1),
        }
        for key, shape in shapes.items():
            assert h5[key].shape == shape, key
        T_da2 = h5["grasps/transforms"][()]
        angle, axis, center = h5["grasps/angle"][()], h5["grasps/axis"][()], h5["grasps/center"][()]
        points, ends = h5["grasps/grasp_points"][()], h5["grasps/end_points"][()]
        qualities = {name: h5[f"grasps/qualities/{name}"][()][:, 0] for name in DA2_QUALITY_FIELDS.values()}
        assert h5["object/file"][()].decode() == "g.ply"
        assert h5["object/scale"][()] == 1.0  # the mesh file is already scaled: DA²'s loader must not scale again
    ours = grasps.transforms[grasps.pairs]
    # DA²'s object frame: ours shifted so that the mesh centroid is the origin
    np.testing.assert_allclose(points, grasps.contacts[grasps.pairs].reshape(-1, 4, 3) - _CENTROID, atol=1e-12)
    np.testing.assert_allclose(center, ours[..., :3, 3] - _CENTROID, atol=1e-12)
    np.testing.assert_allclose(ends.mean(axis=2), center, atol=1e-12)
    # DA²'s marker frame: x = closing axis, y = approach, origin 0.0675 m behind the contacts
    np.testing.assert_allclose(T_da2[..., :3, 0], ours[..., :3, 1], atol=1e-12)
    np.testing.assert_allclose(T_da2[..., :3, 1], ours[..., :3, 0], atol=1e-12)
    np.testing.assert_allclose(T_da2[..., :3, 3], center - 0.0675 * ours[..., :3, 0], atol=1e-12)
    # Dex-Net rebuilds the approach from axis and angle: that must give our approach back
    rebuilt = np.array([_dexnet_rotation(a, t) for a, t in zip(axis.reshape(-1, 3), angle.reshape(-1), strict=True)])
    np.testing.assert_allclose(rebuilt, ours.reshape(-1, 4, 4)[:, :3, :3], atol=1e-9)
    # DA²'s scores of the contacts in its frame, not our figures (those stay under collabot/)
    expected = da2_qualities(points, grasps.normals[grasps.pairs].reshape(-1, 4, 3))
    for name, values in qualities.items():
        np.testing.assert_allclose(values, expected[name], err_msg=name)
    for key, name in DA2_QUALITY_FIELDS.items():
        assert not np.allclose(qualities[name], grasps.pair_quality[key]), name


def _dexnet_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Dex-Net's ``rotated_full_axis``: y = axis, x₀ ∝ (a₁, −a₀, 0), then a turn about y by the angle."""
    x0 = np.array([axis[1], -axis[0], 0.0])
    x0 = x0 / np.linalg.norm(x0) if np.linalg.norm(x0) > 0 else np.array([1.0, 0.0, 0.0])
    c, s = np.cos(angle), np.sin(angle)
    turn = np.column_stack([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.column_stack([x0, axis, np.cross(x0, axis)]) @ turn


def _native_file(path, drop: str | None = None, bad_shape: str | None = None):
    """A file as DA²'s generate_dual_dataset.py writes it: singles a, b, c paired as (a,b), (a,c), (b,c)."""
    rng = np.random.default_rng(7)
    T_mg = np.eye(4)
    T_mg[:3, :3], T_mg[:3, 3] = _TF_ROTATION, _TF_TRANSLATION
    singles = []
    for _ in range(3):
        p1, p2 = rng.uniform(-0.4, 0.4, 3), rng.uniform(-0.4, 0.4, 3)
        p2 = p1 + 0.05 * (p2 - p1) / np.linalg.norm(p2 - p1)
        axis = (p1 - p2) / np.linalg.norm(p1 - p2)
        T_obj_grasp = np.eye(4)
        T_obj_grasp[:3, :3], T_obj_grasp[:3, 3] = _dexnet_rotation(axis, rng.uniform(-3, 3)), 0.5 * (p1 + p2)
        singles.append((T_obj_grasp @ np.linalg.inv(T_mg), p1, p2, T_obj_grasp))
    combos = [(0, 1), (0, 2), (1, 2)]
    data = {
        "grasps/transforms": np.array([(singles[i][0], singles[j][0]) for i, j in combos]),
        "grasps/grasp_points": np.array([(singles[i][1], singles[i][2], singles[j][1], singles[j][2])
                                         for i, j in combos]),
        "grasps/qualities/Force_closure": np.array([[0.9], [0.5], [0.7]]),
        "grasps/qualities/Dexterity": np.array([[0.1], [0.2], [0.3]]),
        "grasps/qualities/Torque_optimization": np.array([[1.0], [2.0], [3.0]]),
    }
    if bad_shape:
        data[bad_shape] = data[bad_shape][:, :-1]
    with h5py.File(path, "w") as h5:
        for key, value in data.items():
            if key != drop:
                h5[key] = value
        if drop != "object/file":
            h5["object/file"] = "abc.obj"
        h5["object/scale"] = 1  # DA² stores the int 1 when it did not rescale
    return singles, combos


def test_real_da2_file_reads_into_consistent_grasp_set(tmp_path):
    path = tmp_path / "abc_1.h5"
    singles, combos = _native_file(path)
    file = read_da2(path)
    grasps = file.grasps
    assert not file.collabot_format and file.object_file == "abc.obj" and file.scale == 1.0
    assert len(grasps) == 3 and grasps.pairs.tolist() == [list(c) for c in combos]  # duplicates merged
    for k, (_, p1, p2, T_obj_grasp) in enumerate(singles):
        np.testing.assert_allclose(grasps.transforms[k], T_obj_grasp, atol=1e-12)
        np.testing.assert_allclose(grasps.contacts[k], [p1, p2])
    np.testing.assert_allclose(grasps.centers, grasps.contacts.mean(axis=1), atol=1e-12)
    side = np.sum((grasps.contacts[:, 0] - grasps.centers) * grasps.closing, axis=1)
    assert np.all(side > 0)  # contact 0 on the +y finger
    np.testing.assert_allclose(grasps.widths, 0.05)
    assert np.all(np.isnan(grasps.normals))
    np.testing.assert_allclose(grasps.pair_quality["force_closure"], [0.9, 0.5, 0.7])
    np.testing.assert_allclose(grasps.pair_quality["torque_optimization"], [1.0, 2.0, 3.0])
    # and writing it back reproduces DA²'s own transforms
    np.testing.assert_array_equal(file.da2_origin, np.zeros(3))  # DA²'s grasps are in its centred frame already
    out = write_da2(tmp_path / "again_1.0.h5", grasps, file.object_file, file.scale, mesh_centroid=file.da2_origin)
    with h5py.File(out, "r") as h5, h5py.File(path, "r") as original:
        np.testing.assert_allclose(h5["grasps/transforms"][()], original["grasps/transforms"][()], atol=1e-12)
        np.testing.assert_allclose(h5["grasps/grasp_points"][()], original["grasps/grasp_points"][()])


@pytest.mark.parametrize(
    "key", ["grasps/transforms", "grasps/grasp_points", "grasps/qualities/Dexterity", "object/file"]
)
def test_missing_key_is_named(tmp_path, key):
    path = tmp_path / "abc_1.h5"
    _native_file(path, drop=key)
    with pytest.raises(ArtifactError, match=f"abc_1.h5: missing key '{key}'"):
        read_da2(path)


@pytest.mark.parametrize("key", ["grasps/grasp_points", "grasps/qualities/Force_closure"])
def test_wrong_shape_is_named(tmp_path, key):
    path = tmp_path / "abc_1.h5"
    _native_file(path, bad_shape=key)
    with pytest.raises(ArtifactError, match=f"key '{key}' has shape"):
        read_da2(path)


def test_unreadable_files_raise_artifact_error(tmp_path):
    with pytest.raises(ArtifactError, match="not found"):
        read_da2(tmp_path / "nope_1.h5")
    (tmp_path / "junk_1.h5").write_text("not hdf5")
    with pytest.raises(ArtifactError, match="not a readable HDF5"):
        read_da2(tmp_path / "junk_1.h5")


def test_version_1_file_is_refused_in_one_line_naming_the_file(tmp_path):
    path = write_da2(tmp_path / "old_1.0.h5", _grasp_set(np.random.default_rng(3)), "old.ply", 1.0,
                     mesh_centroid=_CENTROID)
    with h5py.File(path, "r+") as h5:
        h5["collabot"].attrs["version"] = 1
    with pytest.raises(ArtifactError, match=f"old_1.0.h5: collabot-da2 v1 file .* needs v{FORMAT_VERSION}") as error:
        read_da2(path)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("centroid", [np.zeros(2), np.array([0.0, np.nan, 0.0])])
def test_bad_mesh_centroid_is_refused(tmp_path, centroid):
    with pytest.raises(ArtifactError, match="mesh_centroid must be a finite 3-vector"):
        write_da2(tmp_path / "c_1.0.h5", _grasp_set(np.random.default_rng(4)), "c.ply", 1.0, mesh_centroid=centroid)


def test_empty_pairs_round_trip(tmp_path):
    grasps = _grasp_set(np.random.default_rng(2), m=0)
    grasps = GraspSet(grasps.transforms, grasps.contacts, grasps.normals, grasps.widths,
                      np.zeros((0, 2), dtype=np.int64), {})
    back = read_da2(write_da2(tmp_path / "e_1.0.h5", grasps, "e.obj", 1.0, mesh_centroid=_CENTROID)).grasps
    assert back.pairs.shape == (0, 2) and len(back) == len(grasps) and back.pair_quality == {}


def test_file_names_parse_and_folder_is_listed(tmp_path):
    assert parse_da2_name(da2_filename("1a2b", 0.731)).scale == 0.731
    name = parse_da2_name(tmp_path / "c8440e1075b1b44522de187cba227ff8_0.6321.h5")
    assert name.mesh_id == "c8440e1075b1b44522de187cba227ff8" and name.scale == 0.6321
    for file in ("b_1.h5", "a_0.75.h5", "notes.h5", "a_0.75.txt"):
        (tmp_path / file).write_bytes(b"")
    assert [p.name for p in find_da2_files(tmp_path)] == ["a_0.75.h5", "b_1.h5"]
    with pytest.raises(ArtifactError, match="not a DA² grasp file name"):
        parse_da2_name("notes.h5")
    with pytest.raises(ConfigError, match="missing_dir"):
        find_da2_files(tmp_path / "missing_dir")


def test_mesh_gripper_transform_matches_da2_tf_file():
    expected = np.eye(4)
    expected[:3, :3], expected[:3, 3] = _TF_ROTATION, _TF_TRANSLATION
    np.testing.assert_array_equal(T_MESH_GRIPPER, expected)
