"""Local samples (Eq. 3), shards with checksums, the object-level split and the torch Dataset."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.data.annotate import annotate_grasps
from collabot.data.grasp_set import GraspSet
from collabot.data.local_samples import nearest_targets, random_rotations, sample_view
from collabot.data.options import SampleOptions
from collabot.data.shards import ObjectEntry, split_objects, write_dataset
from collabot.data.torch_dataset import LocalGraspDataset
from collabot.data.view_file import read_view_samples, view_samples_bytes, write_view_samples
from collabot.errors import ArtifactError
from collabot.geometry.grasp_frame import rotation_from_approach_angle
from collabot.grasping.clearance import raycasting_scene
from collabot.grasping.options import AnnotationOptions
from collabot.objects import sample_table
from collabot.objects.options import TableFamily

SAMPLES = SampleOptions(image_width=320, image_height=240, samples_per_view=6, num_points=256)


@pytest.fixture(scope="module")
def annotated():
    table = sample_table(TableFamily(), np.random.default_rng(7))
    mesh = table.mesh()
    grasps = annotate_grasps(mesh, AnnotationOptions(surface_samples=1200, max_grasps=100, pairs=4),
                             np.random.default_rng(0), table.center_of_mass, table.mass)
    return mesh, grasps


@pytest.fixture(scope="module")
def views(annotated):
    mesh, grasps = annotated
    scene, rng = raycasting_scene(mesh), np.random.default_rng(3)
    return [sample_view(scene, mesh.vertices, grasps, R, SAMPLES, rng) for R in random_rotations(4, rng)]


def test_crops_stay_inside_the_box_and_are_centred_on_the_reference(views):
    assert sum(len(view) for view in views) >= 10
    for view in views:
        R = view.T_cam_obj[:3, :3]
        assert view.points.shape == (len(view), SAMPLES.num_points, 3) and view.points.dtype == np.float32
        in_object_frame = view.points.astype(float) @ R  # undo the camera rotation: the cube is object-aligned
        assert np.all(np.abs(in_object_frame) < SAMPLES.crop_half_size_m + 1e-6)
        assert np.all(view.crop_size >= SAMPLES.min_crop_points)


def test_targets_reconstruct_the_annotated_grasp(annotated, views):
    _, grasps = annotated
    for view in views:
        R, p = view.T_cam_obj[:3, :3], view.T_cam_obj[:3, 3]
        centre_cam = view.reference + view.translation
        np.testing.assert_allclose((centre_cam - p) @ R, grasps.centers[view.grasp_index], atol=1e-9)
        rotation = rotation_from_approach_angle(view.approach, view.angle)
        expected = R @ grasps.transforms[view.grasp_index, :3, :3]
        np.testing.assert_allclose(rotation[..., 0], expected[..., 0], atol=1e-9)
        same_or_swapped = np.minimum(np.abs(rotation[..., 1] - expected[..., 1]).max(-1),
                                     np.abs(rotation[..., 1] + expected[..., 1]).max(-1))
        assert same_or_swapped.max() < 1e-9
        # the reference point lies within the offset box of one contact of the grasp
        reference_obj = (view.reference - p) @ R
        gap = np.abs(grasps.contacts[view.grasp_index] - reference_obj[:, None, :]).max(axis=2).min(axis=1)
        assert np.all(gap <= SAMPLES.reference_offset_m + 1e-9)


def test_view_file_round_trip_is_byte_stable(tmp_path, views):
    view = views[0]
    assert view_samples_bytes(view) == view_samples_bytes(view)
    back = read_view_samples(write_view_samples(tmp_path / "v.npz", view))
    for name in ("points", "translation", "angle", "grasp_index", "T_cam_obj"):
        np.testing.assert_array_equal(getattr(back, name), getattr(view, name))
    assert back.visible_grasps == view.visible_grasps
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ArtifactError, match=r"bad\.npz"):
        read_view_samples(tmp_path / "bad.npz")


def test_split_is_object_level_and_deterministic():
    ids = [f"obj-{i}" for i in range(40)]
    split = split_objects(ids, 0.7, seed=1)
    assert not set(split["train"]) & set(split["test"])
    assert sorted(split["train"] + split["test"]) == sorted(ids)
    assert len(split["train"]) == 28
    assert split == split_objects(list(reversed(ids)), 0.7, seed=1)
    assert split != split_objects(ids, 0.7, seed=2)


def _entries(views, count: int) -> list[ObjectEntry]:
    return [ObjectEntry(f"table-{i}", "table", "test", 1.0, f"meshes/{i}.ply", f"grasps/{i}_1.h5", 10,
                        tuple(views)) for i in range(count)]


def test_shards_load_through_the_torch_dataset_and_a_corrupted_shard_is_detected(tmp_path, views):
    folder = tmp_path / "data"
    manifest = write_dataset(folder, _entries(views, 4), {}, [{"object": "x", "stage": "grasps",
                             "category": "local_grasp", "reason": "none"}], 0.5, 0, shard_size=8, generator={})
    assert manifest.is_file()
    total = sum(len(view) for view in views)
    train, test = LocalGraspDataset(folder, "train"), LocalGraspDataset(folder, "test")
    assert len(train) == len(test) == 2 * total
    item = train[len(train) - 1]
    assert item["points"].shape == (SAMPLES.num_points, 3)
    assert {"translation", "approach", "angle", "width", "object_index", "T_cam_obj"} <= set(item)
    train_objects = {int(train[i]["object_index"]) for i in range(len(train))}
    test_objects = {int(test[i]["object_index"]) for i in range(len(test))}
    assert not train_objects & test_objects
    shard = folder / train.shards[0]["file"]
    data = bytearray(shard.read_bytes())
    data[-100] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(ArtifactError, match="checksum mismatch"):
        LocalGraspDataset(folder, "train")
    LocalGraspDataset(folder, "test")  # the other split's shards are untouched


def test_rewriting_a_dataset_replaces_it_whole(tmp_path, views):
    folder = tmp_path / "data"
    write_dataset(folder, _entries(views, 4), {}, [], 0.5, 0, shard_size=4, generator={})
    many = len(list((folder / "shards").iterdir()))
    write_dataset(folder, _entries(views, 2), {}, [], 0.5, 0, shard_size=1000, generator={})
    assert len(list((folder / "shards").iterdir())) == 2 < many
    assert not any(path.name.startswith(".") for path in tmp_path.iterdir())


def test_whole_view_mode_keeps_every_view_point(annotated):
    mesh, grasps = annotated
    whole = SAMPLES.model_copy(update={"crop_mode": "whole"})
    rng = np.random.default_rng(3)
    view = sample_view(raycasting_scene(mesh), mesh.vertices, grasps, random_rotations(1, rng)[0], whole, rng)
    assert len(view) > 0 and np.all(view.crop_size == view.view_points)
    extent = np.abs(view.points.astype(float) @ view.T_cam_obj[:3, :3]).max()
    assert extent > 3 * SAMPLES.crop_half_size_m  # reaches far beyond the local cube
    rng = np.random.default_rng(3)
    local = sample_view(raycasting_scene(mesh), mesh.vertices, grasps, random_rotations(1, rng)[0], SAMPLES, rng)
    shared = {tuple(np.round(p, 9)) for p in view.reference}
    assert len(local) > 0 and all(tuple(np.round(p, 9)) in shared for p in local.reference)


def test_dataset_reads_shards_lazily_in_dataloader_workers(tmp_path, views):
    import torch

    folder = tmp_path / "data"
    write_dataset(folder, _entries(views, 4), {}, [], 0.5, 0, shard_size=8, generator={})
    dataset = LocalGraspDataset(folder, "train")
    assert dataset._handles == {}  # nothing opened until an item is read
    loader = torch.utils.data.DataLoader(dataset, batch_size=4, num_workers=2, shuffle=False)
    points = torch.cat([batch["points"] for batch in loader])
    assert points.shape == (len(dataset), SAMPLES.num_points, 3)
    torch.testing.assert_close(points[-1], dataset[len(dataset) - 1]["points"])


def _grasp(center, approach, closing) -> np.ndarray:
    T = np.eye(4)
    T[:3, 0], T[:3, 1] = approach, closing
    T[:3, 2], T[:3, 3] = np.cross(approach, closing), center
    return T


def test_nearest_target_is_the_seen_contact_nearest_p_then_the_approach_along_the_view_ray():
    x, y, z = np.eye(3)
    transforms = np.stack([_grasp([0.0, 0.0, 0.0], z, y), _grasp([0.0, 0.0, 0.0], x, y), _grasp([0.3, 0.0, 0.0], z, y)])
    contacts = transforms[:, None, :3, 3] + np.array([[0.0, 0.02, 0.0], [0.0, -0.02, 0.0]])
    grasps = GraspSet(transforms, contacts, np.zeros_like(contacts), np.full(3, 0.04), np.zeros((0, 2), np.int64), {})
    seen = np.array([[True, True], [True, True], [True, False]])
    T_cam_obj = np.eye(4)
    T_cam_obj[2, 3] = 2.0  # the camera 2 m below the object, looking up (+z): view rays ≈ +z
    references = np.array([[0.0, 0.03, 0.0], [0.29, 0.02, 0.0], [0.31, -0.02, 0.0]])
    options = SampleOptions(target="nearest")
    chosen = nearest_targets(grasps, seen, np.arange(3), references, T_cam_obj, options)
    # grasps 0 and 1 share their contacts: the one approaching along the ray (+z) wins; grasp 2's
    # −y contact is unseen, so the third point, beside it, is taught grasp 2 by its seen contact
    np.testing.assert_array_equal(chosen, [0, 2, 2])
    only_x = nearest_targets(grasps, seen, np.array([1, 2]), references, T_cam_obj, options)
    np.testing.assert_array_equal(only_x, [1, 2, 2])


def test_nearest_targets_are_annotated_grasps_near_the_reference(annotated):
    mesh, grasps = annotated
    options = SAMPLES.model_copy(update={"target": "nearest"})
    scene, rng = raycasting_scene(mesh), np.random.default_rng(3)
    views = [sample_view(scene, mesh.vertices, grasps, R, options, rng) for R in random_rotations(4, rng)]
    assert sum(len(view) for view in views) >= 10
    bound = np.sqrt(3) * options.reference_offset_m + options.target_approach_weight_m * 2
    for view in views:
        R, p = view.T_cam_obj[:3, :3], view.T_cam_obj[:3, 3]
        np.testing.assert_allclose((view.reference + view.translation - p) @ R, grasps.centers[view.grasp_index],
                                   atol=1e-9)
        reference_obj = (view.reference - p) @ R
        nearest = np.linalg.norm(grasps.contacts[view.grasp_index] - reference_obj[:, None], axis=2).min(axis=1)
        assert np.all(nearest <= bound)  # never farther than the grasp p was drawn from could be
