"""Scenes beyond TABLE-2: library families, tilted starts on a block, and the deterministic plane fit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from collabot.config import load_task
from collabot.errors import ConfigError
from collabot.grasping.candidates import rim_bottom
from collabot.perception.planes import fit_plane
from collabot.scene import sample_scene

ROOT = Path(__file__).resolve().parents[1]


def test_a_chair_task_samples_a_chair_in_the_protocol_mass_range():
    task = load_task(ROOT / "configs/tasks/chair.yaml")
    masses = [sample_scene(task, seed).object.mass for seed in range(10)]
    assert sample_scene(task, 0).object.category == "chair"
    assert min(masses) >= 3.0 and max(masses) <= 6.5


def test_an_unknown_family_is_a_config_error_naming_it():
    task = load_task(ROOT / "configs/tasks/chair.yaml").model_copy(
        update={"object": load_task(ROOT / "configs/tasks/chair.yaml").object.model_copy(update={"family": "sofa"})})
    with pytest.raises(ConfigError, match="sofa"):
        sample_scene(task, 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_tilted_table_rests_on_two_legs_and_the_block(seed):
    task = load_task(ROOT / "configs/tasks/tilted_table.yaml")
    scene = sample_scene(task, seed)
    tilt = np.degrees(np.arccos(scene.T_w_init[2, 2]))
    assert 20.0 <= tilt <= 45.0  # 20–35° drawn, raised to where it rests on the block
    vertices = scene.object.mesh().vertices @ scene.T_w_init[:3, :3].T + scene.T_w_init[:3, 3]
    assert vertices[:, 2].min() > -1e-6  # nothing below the floor
    on_floor = vertices[vertices[:, 2] < 1e-4]
    assert np.ptp(on_floor[:, 0]) > 0.5  # the feet of two legs, one at each end
    (block,) = scene.obstacles
    top = block.center[2] + block.half_size[2]
    surface = np.asarray(scene.object.mesh().sample(20000)) @ scene.T_w_init[:3, :3].T + scene.T_w_init[:3, 3]
    over_block = np.all(np.abs(surface[:, :2] - block.center[:2]) <= block.half_size[:2], axis=1)
    assert over_block.any() and abs(surface[over_block, 2].min() - top) < 0.01  # the top's edge on the block
    centre_of_mass = scene.T_w_init[:3, :3] @ scene.object.center_of_mass + scene.T_w_init[:3, 3]
    assert on_floor[:, 1].min() > centre_of_mass[1] > block.center[1]  # it leans onto the block


def test_untilted_tasks_keep_their_draws():
    """Adding tilted starts drew nothing new for the other tasks: same object, goal and bases."""
    task = load_task(ROOT / "configs/tasks/table2.yaml")
    scene = sample_scene(task, 3)
    assert scene.object.id == "table-b5c9ba5b0c8d" and scene.obstacles == ()
    np.testing.assert_array_equal(scene.T_w_init, np.eye(4))


def test_plane_fit_finds_the_plane_and_is_deterministic():
    rng = np.random.default_rng(0)
    plane = np.c_[rng.uniform(-1, 1, (400, 2)), np.full(400, 0.3) + rng.normal(0, 0.002, 400)]
    clutter = rng.uniform(-1, 1, (200, 3))
    points = np.vstack([plane, clutter])
    normal, offset, inliers = fit_plane(points, threshold=0.01)
    assert abs(abs(normal[2]) - 1.0) < 1e-3 and abs(abs(offset) - 0.3) < 2e-3
    assert set(range(400)) <= set(inliers.tolist()) | set(range(400, 600)) and len(inliers) >= 395
    again = fit_plane(points, threshold=0.01)
    np.testing.assert_array_equal(inliers, again[2])


def test_rim_bottom_ignores_thin_columns_below_the_edge():
    rng = np.random.default_rng(1)
    edge = 0.75 - rng.uniform(0.0, 0.025, 2000)  # a 25 mm slab edge, densely seen
    legs = 0.75 - rng.uniform(0.025, 0.3, 150)  # legs flush with the edge, few points per band
    bottom = rim_bottom(np.concatenate([edge, legs]), 0.75)
    assert 0.72 <= bottom <= 0.73


def _far_task(translate: tuple[float, float], direction: tuple[float, float] = (0.0, 360.0)):
    task = load_task(ROOT / "configs/tasks/table2.yaml")
    ranges = {"translate_m": translate, "direction_deg": direction}
    motion = task.motion.model_copy(update={name: getattr(task.motion, name).model_copy(
        update={"low": low, "high": high}) for name, (low, high) in ranges.items()})
    return task.model_copy(update={"motion": motion})


def test_a_goal_drawn_where_the_robots_cannot_stand_round_it_is_drawn_again():
    """Goals 2.4–2.6 m from the room's centre in any direction: the object fits the room (the
    load-time check) but a team at an axis-aligned goal would stand in the wall; every scene keeps
    the robots' stand-off and footprint between the object and the walls."""
    task = _far_task((2.4, 2.6))
    for seed in range(12):
        scene = sample_scene(task, seed)
        vertices = scene.object.mesh().vertices @ scene.T_w_end[:3, :3].T + scene.T_w_end[:3, 3]
        assert np.abs(vertices[:, :2]).max() + task.robot.base_standoff_m + 0.55 <= 4.0 + 1e-9


def test_a_task_whose_goals_never_leave_the_robots_room_fails_its_scene_naming_the_fields():
    from collabot.errors import StageFailure

    with pytest.raises(StageFailure, match=r"motion\.translate_m and motion\.direction_deg"):
        sample_scene(_far_task((2.9, 3.0), (0.0, 10.0)), 0)  # along +x: always 3 m out
