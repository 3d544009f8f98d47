"""LoGNet training and evaluation on a tiny generated dataset: determinism, resume, frames, baselines."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from collabot.data.annotate import annotate_grasps
from collabot.data.local_samples import random_rotations, sample_view
from collabot.data.options import SampleOptions
from collabot.data.shards import ObjectEntry, read_split, write_dataset
from collabot.errors import ConfigError
from collabot.grasping.analytic_local import analytic_local_grasp
from collabot.grasping.clearance import raycasting_scene
from collabot.grasping.options import AnnotationOptions
from collabot.lognet.evaluation import Predictions, check_validity, evaluation_subset, object_frame_poses, score
from collabot.lognet.options import TrainingConfig
from collabot.lognet.runtime import load_checkpoint
from collabot.lognet.training import train_lognet
from collabot.objects import sample_table
from collabot.objects.options import TableFamily

ANNOTATION = AnnotationOptions(surface_samples=1000, max_grasps=80, pairs=0)
SAMPLES = SampleOptions(image_width=320, image_height=240, samples_per_view=6, num_points=256)
SMALL_NET = {"point_dims": (32, 64, 128), "head_dims": (64,)}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """Four tables (two views each) written as a dataset with their meshes."""
    folder = tmp_path_factory.mktemp("data") / "tables"
    staging = tmp_path_factory.mktemp("meshes")
    entries, files = [], {}
    for i in range(4):
        table = sample_table(TableFamily(), np.random.default_rng(10 + i))
        mesh = table.mesh()
        grasps = annotate_grasps(mesh, ANNOTATION, np.random.default_rng(i), table.center_of_mass, table.mass)
        rng = np.random.default_rng(100 + i)
        views = tuple(sample_view(raycasting_scene(mesh), mesh.vertices, grasps, R, SAMPLES, rng)
                      for R in random_rotations(2, rng))
        mesh_path = staging / f"{i}.ply"
        mesh.export(mesh_path)
        files[f"meshes/{i}.ply"] = mesh_path
        entries.append(ObjectEntry(f"table-{i}", "table", "test", 1.0, f"meshes/{i}.ply", f"grasps/{i}.h5",
                                   len(grasps), views))
    generator = {"config": {"annotation": ANNOTATION.model_dump(mode="json")}}
    write_dataset(folder, entries, files, [], 0.5, 0, shard_size=64, generator=generator)
    return folder


def _config(**changes) -> TrainingConfig:
    base = {"name": "t", "dataset": "unused", "epochs": 2, "batch_size": 8, "threads": 1, "model": SMALL_NET}
    return TrainingConfig(**{**base, **changes})


def _weights(path) -> dict[str, torch.Tensor]:
    return load_checkpoint(path)[0].state_dict()


def test_training_is_deterministic_and_resumes_to_the_same_weights(dataset, tmp_path):
    full = train_lognet(_config(), dataset, tmp_path / "full")
    again = train_lognet(_config(), dataset, tmp_path / "again")
    assert len(full.records) == 2 and full.metrics_csv.is_file()
    for name, tensor in _weights(full.last_checkpoint).items():
        torch.testing.assert_close(tensor, _weights(again.last_checkpoint)[name], rtol=0, atol=0)

    class Interrupted(Exception):
        pass

    def stop_after_first(record):
        if record.epoch == 0:
            raise Interrupted

    with pytest.raises(Interrupted):
        train_lognet(_config(), dataset, tmp_path / "resumed", on_epoch=stop_after_first)
    resumed = train_lognet(_config(), dataset, tmp_path / "resumed")
    assert resumed.resumed_at_epoch == 1 and [r.epoch for r in resumed.records] == [0, 1]
    for name, tensor in _weights(full.last_checkpoint).items():
        torch.testing.assert_close(tensor, _weights(resumed.last_checkpoint)[name], rtol=0, atol=0)

    with pytest.raises(ConfigError, match="other settings"):
        train_lognet(_config(learning_rate=0.01), dataset, tmp_path / "full")


def test_ground_truth_poses_are_valid_on_the_true_meshes(dataset):
    """The frame chain camera → object of the evaluation, checked with the annotated grasps themselves."""
    split = read_split(dataset, "test")
    truth = Predictions(split["translation"].astype(float), split["approach"].astype(float),
                        split["angle"].astype(float))
    outcome = check_validity(dataset, split, object_frame_poses(split, truth), ANNOTATION, seed=0)
    row = score(split, truth, outcome)
    assert row["valid_pct"] >= 90.0, row
    assert row["translation_err_cm_mean"] < 1e-4 and row["inplane_err_deg_mean"] < 1e-3
    shifted = Predictions(truth.translation + np.array([0.0, 0.0, 0.5]), truth.approach, truth.angle)
    assert score(split, shifted, check_validity(dataset, split, object_frame_poses(split, shifted), ANNOTATION,
                                                seed=0))["valid_pct"] < row["valid_pct"]


def test_analytic_baseline_grasps_a_seen_slab_from_its_rim():
    """A crop of a 3 cm board's top face and rim (its underside unseen): the slab is inferred."""
    rng = np.random.default_rng(0)
    top = np.column_stack([rng.uniform(-0.1, 0.05, 3000), rng.uniform(-0.1, 0.1, 3000), np.full(3000, 0.015)])
    rim = np.column_stack([np.full(600, 0.05), rng.uniform(-0.1, 0.1, 600), rng.uniform(-0.015, 0.015, 600)])
    crop = np.concatenate([top, rim]) - np.array([0.04, 0.0, 0.015])  # reference point on the top, near the rim
    camera_offset = np.array([0.5, 0.0, 0.6])  # p in the camera frame; the camera is at −p: above and outside
    pose = analytic_local_grasp(crop, -camera_offset, ANNOTATION, rng)
    assert np.isfinite(pose).all()
    np.testing.assert_allclose(abs(pose[2, 1]), 1.0, atol=0.05)  # closes vertically across the slab
    assert pose[0, 0] < -0.5  # approaches from outside the rim, along −x


def _constant_lognet(approach: np.ndarray, angle: float):
    """A real LoGNet whose last head layers are zero but for their biases: every crop gets the same grasp."""
    from collabot.lognet.runtime import LoGNet, LoGNetConfig

    model = LoGNet(LoGNetConfig(point_dims=(16, 32), head_dims=(16,), num_points=128)).eval()
    with torch.no_grad():
        for head, bias in ((model.translation_head, [0.0, 0.0, 0.0]), (model.approach_head, approach),
                           (model.angle_head, [np.cos(2 * angle), np.sin(2 * angle)])):
            head[-1].weight.zero_()
            head[-1].bias.copy_(torch.as_tensor(bias, dtype=torch.float32))
    return model


def test_lognet_candidates_keep_only_grasps_that_close_on_the_cloud(scene, cloud):
    """Approach +x, closing vertical at every reference point: only rim points facing −x survive."""
    from collabot.lognet.candidates import generate_lognet_candidates
    from collabot.robots.gripper import ROBOTIQ_2F85

    model = _constant_lognet(np.array([1.0, 0.0, 0.0]), np.pi / 2)
    candidates = generate_lognet_candidates(cloud, scene.T_w_init, model, ROBOTIQ_2F85, 6, 0.05, 0.1, 0.5,
                                            np.random.default_rng(0))
    assert 1 <= len(candidates) <= 6
    assert [c.label for c in candidates] == list(range(1, len(candidates) + 1))
    T_w_o = scene.T_w_init
    top = max(p.center[2] + p.half_size[2] for p in scene.object.parts)
    for candidate in candidates:
        T_w_g = T_w_o @ candidate.grasp.T_o_g
        cone = np.cos(np.arctan(0.5))  # re-centring on the cloud's contacts may tilt within the friction cone
        assert T_w_g[0, 0] > cone - 1e-6 and abs(T_w_g[2, 1]) > cone - 1e-6  # the approach; vertical closing
        assert abs(T_w_g[2, 3] - (T_w_o[2, 3] + top - candidate.grasp.width / 2)) < 0.01  # across the top slab
        assert candidate.grasp.width < ROBOTIQ_2F85.stroke
    wrong = _constant_lognet(np.array([0.0, 0.0, 1.0]), 0.0)  # approach from below, closing along y: never valid
    assert generate_lognet_candidates(cloud, scene.T_w_init, wrong, ROBOTIQ_2F85, 6, 0.05, 0.1, 0.5,
                                      np.random.default_rng(0)) == []


def test_each_view_is_cropped_alone_and_predicted_in_its_cameras_frame(cloud):
    """A network that always says 'grasp centre 2 cm along the camera's z from p': per view, the
    centres sit 2 cm from that view's own points along that view's camera axis."""
    from scipy.spatial.transform import Rotation

    from collabot.lognet.candidates import predict_per_view
    from collabot.perception import PointCloud

    model = _constant_lognet(np.array([0.0, 0.0, 1.0]), 0.0)
    with torch.no_grad():
        model.translation_head[-1].bias.copy_(torch.tensor([0.0, 0.0, 0.2]))  # × point_scale_m 0.1
    halves = (cloud.points[:, 0] > np.median(cloud.points[:, 0])).astype(np.int64)
    two_views = PointCloud(cloud.points, cloud.normals, halves, cloud.source)
    cameras = {0: np.eye(4), 1: np.eye(4)}
    cameras[1][:3, :3] = Rotation.from_euler("x", 90, degrees=True).as_matrix()  # camera z = world −y
    poses = predict_per_view(two_views, model, 0.05, 0.1, cameras, np.random.default_rng(0))[:, 0]  # M = 1
    poses = poses[np.isfinite(poses).all(axis=(1, 2))]  # crops with too few points give none
    assert len(poses) > 10
    for view, axis in ((0, np.array([0.0, 0.0, 1.0])), (1, cameras[1][:3, 2])):
        own = cloud.points[halves == view]
        references = poses[:, :3, 3] - 0.02 * axis
        distance = np.linalg.norm(own[None] - references[:, None], axis=2).min(axis=1)
        mine = distance < 1e-6  # the poses whose reference point is one of this view's points
        assert mine.sum() >= 5
        np.testing.assert_allclose(poses[mine, :3, 0], np.tile(axis, (mine.sum(), 1)), atol=1e-6)  # approach = cam z
    assert len(predict_per_view(two_views, model, 0.05, 0.1, {}, np.random.default_rng(0))) > 0  # no cameras: one view


def test_evaluation_subset_is_seeded_ordered_and_whole_when_not_smaller():
    split = {"points": np.arange(40.0).reshape(20, 2), "object_index": np.arange(20)}
    subset = evaluation_subset(split, 8, seed=3)
    assert len(subset["points"]) == 8
    assert np.all(np.diff(subset["object_index"]) > 0)  # stored order kept
    assert np.array_equal(subset["points"], split["points"][subset["object_index"]])  # rows stay together
    assert np.array_equal(evaluation_subset(split, 8, seed=3)["object_index"], subset["object_index"])
    assert not np.array_equal(evaluation_subset(split, 8, seed=4)["object_index"], subset["object_index"])
    assert evaluation_subset(split, None, seed=3) is split
    assert evaluation_subset(split, 20, seed=3) is split
