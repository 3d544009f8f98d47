"""Thin-edge pinches on furniture beyond tables: crates, bookcases, desks; none on a closed cabinet."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.geometry import invert_transform
from collabot.grasping import ROBOTIQ_2F85, generate_edge_candidates
from collabot.grasping.grasp import GraspPose
from collabot.grasping.refine import refine_for_balance
from collabot.grasping.strips import edge_sites, strip_pinch
from collabot.objects.families import sample_family
from collabot.perception import PointCloud
from collabot.perception.camera import CameraIntrinsics, look_at
from collabot.perception.cloud import sample_object_cloud


def _voxel_cloud(family: str, seed: int = 0) -> tuple[PointCloud, object]:
    """The family's surface sampled densely and thinned to the fusion's 1 cm voxels, object frame."""
    obj = sample_family(family, np.random.default_rng(seed))
    cloud = sample_object_cloud(obj, np.eye(4), 40000, 0.002, np.random.default_rng(1))
    _, first = np.unique(np.floor(cloud.points / 0.01).astype(np.int64), axis=0, return_index=True)
    return PointCloud(cloud.points[first], cloud.normals[first], np.zeros(len(first)), "mesh"), obj


def _candidates(cloud: PointCloud, edges: str = "rim_first"):
    return generate_edge_candidates(cloud, np.eye(4), ROBOTIQ_2F85, 10, 0.05, 0.015, 0.5, edges=edges)


def test_a_crate_is_pinched_across_its_walls_from_above():
    cloud, obj = _voxel_cloud("crate")
    slat = obj.params["slat_thickness_m"]
    candidates = _candidates(cloud)
    assert len(candidates) == 10
    for c in candidates:
        g = c.grasp
        np.testing.assert_allclose(g.approach, [0.0, 0.0, -1.0], atol=1e-9)
        assert abs(g.closing[2]) < 1e-9
        assert slat - 0.01 <= g.width <= slat + 0.015  # whole 1 cm cells across the wall
        # the fingers close on the wall's top slat, just below the crate's rim
        assert obj.params["height_m"] - 0.04 < g.T_o_g[2, 3] < obj.params["height_m"]
        T_g_o = invert_transform(g.T_o_g)
        assert not ROBOTIQ_2F85.collides(cloud.points @ T_g_o[:3, :3].T + T_g_o[:3, 3])


def _valid_sites(cloud: PointCloud):
    sites = edge_sites(cloud.points, ROBOTIQ_2F85, 0.05, 0.015)
    return [s for s in sites if strip_pinch(s.center, s.approach, s.closing, s.width, cloud.points, ROBOTIQ_2F85)]


def test_a_bookcase_is_pinched_at_the_front_edges_of_its_sides_and_shelves():
    cloud, obj = _voxel_cloud("shelf")
    sites = _valid_sites(cloud)
    front = obj.params["depth_m"] / 2
    at_front = [s for s in sites if np.allclose(s.approach, [0.0, -1.0, 0.0])]
    assert len(at_front) >= 10
    assert {int(np.argmax(np.abs(s.closing))) for s in at_front} == {0, 2}  # across the sides and the shelves
    for s in at_front:
        assert front - 0.04 < s.center[1] < front


def test_a_desk_is_pinched_along_the_free_part_of_its_top():
    cloud, obj = _voxel_cloud("desk")
    candidates = _candidates(cloud)
    assert candidates
    top = obj.params["height_m"]
    for c in candidates:
        assert abs(c.grasp.closing[2]) > 0.99 or abs(c.grasp.approach[2]) < 1e-9
        assert c.grasp.T_o_g[2, 3] > top - 0.1  # at the top, never down the pedestal's flush faces


def test_a_closed_cabinet_has_no_thin_edge_a_parallel_gripper_can_pinch():
    cloud, _ = _voxel_cloud("cabinet")
    assert _valid_sites(cloud) == []


def test_a_table_with_a_full_rim_keeps_the_rim_candidates_alone():
    cloud, _ = _voxel_cloud("table_rect")
    rim, first = _candidates(cloud, edges="rim"), _candidates(cloud)
    assert len(rim) == 10
    for a, b in zip(rim, first, strict=True):
        np.testing.assert_array_equal(a.grasp.T_o_g, b.grasp.T_o_g)


@pytest.mark.parametrize("family", ["crate", "shelf"])
def test_every_edge_site_is_thinner_than_the_open_gripper(family):
    cloud, _ = _voxel_cloud(family)
    sites = edge_sites(cloud.points, ROBOTIQ_2F85, 0.05, 0.015)
    assert sites
    assert all(0.0 < s.width <= ROBOTIQ_2F85.stroke - 0.02 for s in sites)
    assert all(abs(s.approach @ s.closing) < 1e-9 for s in sites)


def test_a_pinch_inside_a_solid_block_or_in_the_air_is_invalid():
    block = np.stack(np.meshgrid(*[np.arange(-0.1, 0.1, 0.01)] * 3), axis=-1).reshape(-1, 3)
    down, across = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
    assert strip_pinch(np.zeros(3), down, across, 0.02, block, ROBOTIQ_2F85) is None  # fingers in the block
    assert strip_pinch(np.array([0.0, 0.0, 1.0]), down, across, 0.02, block, ROBOTIQ_2F85) is None  # nothing held


def test_balance_refinement_slides_wall_pinches_along_the_wall():
    """Two pinches on a crate's long walls, off the centre of mass: refinement slides them along
    the walls (each re-checked as a thin-edge pinch) until the grasp line passes over it."""
    cloud, _ = _voxel_cloud("crate")
    candidates = [c for c in _candidates(cloud, edges="all") if abs(c.grasp.closing[1]) > 0.99]
    sides = {np.sign(c.grasp.T_o_g[1, 3]): c.grasp for c in candidates}
    assert set(sides) == {-1.0, 1.0}
    shifted = [GraspPose(g.T_o_g.copy(), g.width, g.contacts, g.normals) for g in sides.values()]
    for g in shifted:
        g.T_o_g[0, 3] = 0.04 if g.T_o_g[1, 3] > 0 else 0.03  # both off the centre (x = 0) the same way
    com = np.zeros(3)
    refined = refine_for_balance(shifted, cloud, np.eye(4), com, ROBOTIQ_2F85, 0.5)
    before = abs(np.mean([g.T_o_g[0, 3] for g in shifted]))
    after = abs(np.mean([g.T_o_g[0, 3] for g in refined]))
    assert after < before - 0.02
    for g in refined:
        T_g_o = invert_transform(g.T_o_g)
        assert not ROBOTIQ_2F85.collides(cloud.points @ T_g_o[:3, :3].T + T_g_o[:3, 3])


def test_with_cameras_every_crate_candidate_leaves_the_true_crate_clear():
    """Judged with four mast cameras' free space, the crate's wall pinches still come, and none of
    their open grippers enters the crate's true boards (sampled through their volume)."""
    cloud, obj = _voxel_cloud("crate")
    K = CameraIntrinsics.from_fovy(320, 240, 45.0)
    cameras = [(look_at(np.array([2.0 * np.cos(a), 2.0 * np.sin(a), 1.6]), np.array([0.0, 0.0, 0.3])), K)
               for a in np.radians([20.0, 110.0, 200.0, 290.0])]
    candidates = generate_edge_candidates(cloud, np.eye(4), ROBOTIQ_2F85, 10, 0.05, 0.015, 0.5, cameras=cameras)
    assert len(candidates) == 10
    solid = np.concatenate([_volume(part) for part in obj.parts])
    for c in candidates:
        T_g_o = invert_transform(c.grasp.T_o_g)
        assert not ROBOTIQ_2F85.collides(solid @ T_g_o[:3, :3].T + T_g_o[:3, 3])


def _volume(part, step: float = 0.004) -> np.ndarray:
    """Points through a box part's volume (object frame)."""
    axes = [np.arange(-h + step / 2, h, step) if h > step else np.zeros(1) for h in part.half_size]
    local = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return local @ part.rotation.T + part.center
