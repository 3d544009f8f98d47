"""Antipodal grasp annotation: contacts on the surface, friction cones, gripper clearance, dual-grasp scores."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from collabot.data.annotate import annotate_grasps
from collabot.errors import StageFailure
from collabot.geometry.grasp_frame import approach_angle_from_rotation, rotation_from_approach_angle
from collabot.grasping.clearance import GripperClearance, raycasting_scene, sample_surface
from collabot.grasping.options import AnnotationOptions
from collabot.objects import sample_table
from collabot.objects.options import TableFamily
from collabot.robots.gripper import ROBOTIQ_2F85

OPTIONS = AnnotationOptions(surface_samples=1500, max_grasps=120, pairs=12)


@pytest.fixture(scope="module")
def table():
    return sample_table(TableFamily(), np.random.default_rng(2))


@pytest.fixture(scope="module")
def table_grasps(table):
    return annotate_grasps(table.mesh(), OPTIONS, np.random.default_rng(0), table.center_of_mass, table.mass)


def test_contacts_lie_on_the_surface(table, table_grasps):
    scene = raycasting_scene(table.mesh())
    import open3d as o3d

    distance = scene.compute_distance(o3d.core.Tensor(table_grasps.contacts.reshape(-1, 3).astype(np.float32)))
    assert len(table_grasps) > 20
    assert distance.numpy().max() < 1e-4


def test_normals_oppose_within_the_friction_cone(table_grasps):
    cos_limit = np.cos(np.arctan(OPTIONS.friction))
    y = table_grasps.closing  # contact 0 lies on the +y side: its finger pushes along −y
    n0, n1 = table_grasps.normals[:, 0], table_grasps.normals[:, 1]
    assert np.all(np.einsum("ij,ij->i", n0, -y) >= cos_limit - 1e-9)
    assert np.all(np.einsum("ij,ij->i", n1, y) >= cos_limit - 1e-9)
    np.testing.assert_allclose(np.linalg.norm(n0, axis=1), 1.0, atol=1e-9)
    assert np.all(table_grasps.widths <= ROBOTIQ_2F85.stroke - OPTIONS.width_margin_m + 1e-9)
    midpoint = table_grasps.contacts.mean(axis=1)
    np.testing.assert_allclose(table_grasps.centers, midpoint, atol=1e-12)
    R = table_grasps.transforms[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)


def test_no_gripper_collision_with_a_denser_independent_check():
    board = trimesh.creation.box(extents=[0.6, 0.4, 0.03])
    grasps = annotate_grasps(board, OPTIONS, np.random.default_rng(1))
    assert len(grasps) > 10
    points, _ = sample_surface(board, 200_000, np.random.default_rng(9))
    shrunk = type(ROBOTIQ_2F85)(finger_thickness=0.010, finger_half_depth=0.010, palm_half_width=0.043,
                                palm_half_depth=0.033, palm_length=0.118)  # 1-2 mm inside the checked boxes
    for T in grasps.transforms:
        points_g = (points - T[:3, 3]) @ T[:3, :3]
        assert not shrunk.collides(points_g)


def test_a_gripper_inside_the_object_is_rejected():
    board = trimesh.creation.box(extents=[0.6, 0.4, 0.03])
    clearance = GripperClearance(board, 0.005, ROBOTIQ_2F85, np.random.default_rng(0))
    middle = np.array([[[0.0, 0.0, 0.015], [0.0, 0.0, -0.015]]])  # across the board, far from every edge
    edge = np.array([[[0.29, 0.0, 0.015], [0.29, 0.0, -0.015]]])  # across the board, 1 cm from its edge
    _, free_middle = clearance.free_angles(middle, 12)
    _, free_edge = clearance.free_angles(edge, 12)
    assert not free_middle.any()
    assert free_edge.any() and not free_edge.all()


def test_degenerate_mesh_yields_a_local_grasp_failure():
    sheet = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]])
    with pytest.raises(StageFailure) as failure:
        annotate_grasps(sheet, OPTIONS, np.random.default_rng(0))
    assert failure.value.category == "local_grasp"


def test_dual_grasps_are_far_apart_and_scored(table_grasps):
    pairs = table_grasps.pairs
    assert len(pairs) == OPTIONS.pairs
    gap = np.linalg.norm(table_grasps.centers[pairs[:, 0]] - table_grasps.centers[pairs[:, 1]], axis=1)
    assert np.all(gap >= OPTIONS.min_pair_distance_m)
    quality = table_grasps.pair_quality
    assert set(quality) == {"force_closure", "dexterity", "torque_optimization"}
    assert np.all(quality["dexterity"] >= 0) and np.all(quality["force_closure"] >= 0)
    assert np.isfinite(quality["torque_optimization"]).any()


def test_annotation_is_deterministic(table):
    a = annotate_grasps(table.mesh(), OPTIONS, np.random.default_rng(4), table.center_of_mass, table.mass)
    b = annotate_grasps(table.mesh(), OPTIONS, np.random.default_rng(4), table.center_of_mass, table.mass)
    np.testing.assert_array_equal(a.transforms, b.transforms)
    np.testing.assert_array_equal(a.pairs, b.pairs)


def test_approach_angle_round_trip():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[0] = [0.0, 0.0, 1.0]  # vertical approach: the reference axis falls back to +y
    alpha = rng.uniform(0, np.pi, 50)
    R = rotation_from_approach_angle(v, alpha)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    v_back, alpha_back = approach_angle_from_rotation(R)
    np.testing.assert_allclose(v_back, v, atol=1e-9)
    np.testing.assert_allclose(alpha_back, alpha, atol=1e-9)
    flipped = R.copy()
    flipped[:, :, 1:] *= -1  # fingers swapped: the same grasp, α + π
    np.testing.assert_allclose(approach_angle_from_rotation(flipped)[1], alpha, atol=1e-9)


def test_most_open_angle_is_the_middle_of_the_widest_free_run():
    from collabot.grasping.clearance import most_open_angle

    free = np.array([1, 1, 0, 0, 1, 1, 1, 1, 1, 0, 0, 1], dtype=bool)  # runs: {11, 0, 1} and {4..8}
    assert most_open_angle(free) == 6
    wrapped = np.array([1, 1, 1, 0, 0, 0, 0, 1, 1, 1, 1, 1], dtype=bool)  # one run 7..11, 0..2 across the end
    assert most_open_angle(wrapped) == 10  # eight free angles 7..2: the lower of the two middles
    assert most_open_angle(np.ones(12, dtype=bool)) == 0
