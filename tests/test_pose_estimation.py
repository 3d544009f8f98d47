"""Camera poses from RGB-D images (the colmap camera-pose mode), the sweep plan, and a clear error for a
missing open-vocabulary checkpoint."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from collabot.config import load_task
from collabot.errors import ConfigError, StageFailure
from collabot.geometry import rotation_about_z
from collabot.perception.camera import SceneRenderer, look_at
from collabot.perception.capture import capture_robot_views
from collabot.perception.extra_views import localize_robot_views, sweep_plan
from collabot.perception.open_vocab import clipseg_segmenter
from collabot.perception.pose_estimation import apply_estimated_poses, estimate_camera_poses, pose_errors
from collabot.pipeline.options import StageOptions
from collabot.scene import sample_scene
from collabot.sim.env import make_env

ROOT = Path(__file__).resolve().parents[1]

# a speckled floor and textured boxes: features everywhere, none repeating
TEXTURED_XML = """
<mujoco><asset>
  <texture name="speckle" type="2d" builtin="flat" mark="random" random="0.3" rgb1=".45 .45 .45"
           markrgb=".9 .9 .8" width="128" height="128"/>
  <material name="floor" texture="speckle"/>
  <texture name="box" type="cube" builtin="checker" rgb1=".8 .2 .1" rgb2=".1 .3 .8" width="64" height="64"
           mark="random" random="0.2" markrgb="1 1 0"/>
  <material name="box" texture="box"/>
</asset><worldbody>
  <light pos="0 0 4" dir="0 0 -1" directional="true"/>
  <geom type="plane" size="3 3 0.1" material="floor"/>
  <geom type="box" pos="0 0 0.3" size="0.3 0.2 0.3" material="box"/>
  <geom type="box" pos="0.6 0.5 0.15" size="0.15 0.15 0.15" rgba=".2 .7 .2 1"/>
  <geom type="cylinder" pos="-0.5 0.4 0.25" size="0.12 0.25" rgba=".9 .8 .1 1"/>
</worldbody></mujoco>
"""


def _around(degrees: float) -> np.ndarray:
    """A camera 2.2 m from the scene centre at ``degrees`` round it, 1.5 m up, looking at the boxes."""
    a = np.deg2rad(degrees)
    return look_at(np.array([2.2 * np.cos(a), 2.2 * np.sin(a), 1.5]), np.array([0.0, 0.0, 0.2]))


@pytest.fixture(scope="module")
def textured_views():
    """Three nearby views of the textured scene and one looking away from it; true poses kept."""
    model = mujoco.MjModel.from_xml_string(TEXTURED_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = SceneRenderer(model, 320, 240, 60.0)
    away = look_at(np.array([-2.2, 0.0, 1.5]), np.array([-4.0, 0.0, 1.2]))
    try:
        views = [renderer.capture(data, T, i) for i, T in enumerate([_around(0), _around(8), _around(16), away])]
    finally:
        renderer.close()
    return views


def _hide_poses(views, keep: int = 0):
    """The views with every pose but ``keep``'s replaced by identity: the estimator must not use them."""
    return [view if i == keep else replace(view, T_w_c=np.eye(4)) for i, view in enumerate(views)]


def test_poses_of_nearby_textured_views_are_recovered_in_the_anchor_frame(textured_views):
    views = textured_views[:3]
    estimate = estimate_camera_poses(_hide_poses(views), views[0].T_w_c)
    assert estimate.unregistered == ()
    positions, angles = pose_errors([estimate.T_w_c[v.view_id] for v in views], [v.T_w_c for v in views])
    assert positions.max() < 0.05, positions
    assert angles.max() < 1.0, angles
    assert min(estimate.consistency.values()) > 0.98
    assert set(estimate.timings) == {"extract", "match", "pnp", "verify_refine"}
    posed = apply_estimated_poses(_hide_poses(views), estimate)
    np.testing.assert_allclose(posed[2].T_w_c, estimate.T_w_c[2])


def test_a_view_sharing_nothing_is_flagged_and_never_given_a_pose(textured_views):
    views = _hide_poses([textured_views[0], textured_views[3]])
    estimate = estimate_camera_poses(views, textured_views[0].T_w_c)
    assert estimate.unregistered == (3,)
    assert 3 not in estimate.T_w_c
    with pytest.raises(StageFailure, match=r"view\(s\) \[3\]") as failure:
        apply_estimated_poses(views, estimate)
    assert failure.value.category == "perception"
    assert [v.view_id for v in apply_estimated_poses(views, estimate, require_all=False)] == [0]


def test_only_the_named_pairs_are_matched(textured_views):
    views = textured_views[:3]
    # view 2 may only pair with view 1, which has no pair with the anchor
    estimate = estimate_camera_poses(_hide_poses(views), views[0].T_w_c, pairs=[(1, 2)])
    assert estimate.unregistered == (1, 2)
    with pytest.raises(ValueError, match=r"\[7\]"):
        estimate_camera_poses(views, views[0].T_w_c, anchor=7)


def test_robot_cameras_of_a_table2_scene_are_localized_from_robot_0_through_a_sweep():
    task = load_task(ROOT / "configs" / "tasks" / "table2.yaml")
    scene = sample_scene(task, 4)  # robots 41 deg apart round the table: a short sweep
    env = make_env(scene, task.robot, StageOptions().sim)
    target = scene.T_w_init[:3, 3]
    views = capture_robot_views(env, target, 320, 240)
    posed, estimate = localize_robot_views(env, _hide_poses(views), target)
    env.close()
    assert [v.view_id for v in posed] == [0, 1] and len(estimate.T_w_c) > 2
    positions, angles = pose_errors([v.T_w_c for v in posed], [v.T_w_c for v in views])
    assert positions[1] < 0.05 and angles[1] < 1.0, (positions, angles)


def test_pose_errors_are_metres_and_degrees():
    T = np.eye(4)
    moved = np.eye(4)
    moved[:3, :3] = rotation_about_z(np.deg2rad(30.0))
    moved[:3, 3] = [0.03, 0.04, 0.0]
    positions, angles = pose_errors([moved, T], [T, T])
    np.testing.assert_allclose(positions, [0.05, 0.0], atol=1e-12)
    np.testing.assert_allclose(angles, [30.0, 0.0], atol=1e-9)


def test_sweep_reaches_each_camera_the_short_way_in_small_steps():
    target = np.array([0.5, 0.0])
    # camera 1 a quarter turn anticlockwise at a larger radius, camera 2 a third of a turn clockwise
    cameras = target + np.array([[2.0, 0.0], [0.0, 3.0], [2.0 * np.cos(-2.1), 2.0 * np.sin(-2.1)]])
    positions, arcs = sweep_plan(cameras, target, step_deg=10.0)
    assert [arc[0] for arc in arcs] == [0, 0] and [arc[-1] for arc in arcs] == [1, 2]
    for arc in arcs:
        xy = np.array([cameras[i] if i < 3 else positions[i - 3] for i in arc]) - target
        angles = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
        assert np.all(np.abs(np.diff(np.degrees(angles))) <= 10.0 + 1e-9)
        assert np.all(np.diff(angles) > 0) or np.all(np.diff(angles) < 0)
    radii = np.hypot(*(positions[[i - 3 for i in arcs[0][1:-1]]] - target).T)
    assert np.all(np.diff(radii) > 0) and radii.min() > 2.0 and radii.max() < 3.0
    assert len(positions) == len(arcs[0]) + len(arcs[1]) - 4


def test_missing_open_vocab_checkpoint_is_one_line_naming_the_path(tmp_path):
    checkpoint = tmp_path / "weights" / "clipseg-rd64-refined"
    with pytest.raises(ConfigError) as error:
        clipseg_segmenter(str(checkpoint))
    message = str(error.value)
    assert str(checkpoint) in message
    assert "\n" not in message


@pytest.mark.slow
def test_the_pipeline_fuses_with_estimated_camera_poses():
    """``perception.camera_poses: colmap``: robot 1's pose comes from the images (robot 0's known),
    its error is recorded, and the fused cloud is as accurate as with the simulator's poses."""
    from collabot.config import load_task
    from collabot.perception.options import PerceptionOptions
    from collabot.pipeline.options import StageOptions
    from collabot.pipeline.steps import perceive
    from collabot.scene import sample_scene

    task = load_task(Path(__file__).resolve().parents[1] / "configs/tasks/table2.yaml")
    scene = sample_scene(task, 3)
    sim = StageOptions().sim
    estimated = perceive(scene, task.object, task.start, task.robot, PerceptionOptions(camera_poses="colmap"),
                         sim).report
    known = perceive(scene, task.object, task.start, task.robot, PerceptionOptions(), sim).report
    assert estimated.pose_position_error_m < 0.05 and estimated.pose_rotation_error_deg < 2.0
    assert abs(estimated.quality["chamfer_visible_m"] - known.quality["chamfer_visible_m"]) < 0.002
