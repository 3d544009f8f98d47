"""The robustness factors: sensor noise on the camera views, and the simulated object made
heavier, off-centre or more slippery than the model every earlier stage keeps."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from collabot.errors import StageFailure
from collabot.geometry.se3 import angle_between_rotations
from collabot.grasping.candidates import top_slab
from collabot.perception.camera import CameraIntrinsics, CameraView, look_at
from collabot.perception.sensor_noise import misplaced_camera, noisy_depth, with_sensor_noise
from collabot.sim.env import make_env
from collabot.sim.options import PerturbationOptions
from collabot.sim.perturbation import perturb_object
from collabot.sim.rollout import Monitor

K = CameraIntrinsics.from_fovy(80, 60, 60.0)


def _view() -> CameraView:
    depth = np.full((K.height, K.width), 2.0, dtype=np.float32)
    depth[:10] = 0.0  # sky: nothing hit
    T = look_at(np.array([2.0, 0.0, 1.6]), np.array([0.0, 0.0, 0.5]))
    return CameraView(0, np.zeros((K.height, K.width, 3), np.uint8), depth, np.zeros(depth.shape, int), T, K, 0.0)


def test_depth_noise_has_its_spread_and_leaves_misses_alone():
    view = noisy_depth(_view(), 0.01, np.random.default_rng(0))
    assert np.all(view.depth[:10] == 0.0)
    assert np.std(view.depth[10:] - 2.0) == pytest.approx(0.01, rel=0.1)
    assert np.array_equal(noisy_depth(_view(), 0.0, np.random.default_rng(0)).depth, _view().depth)


def test_camera_pose_noise_moves_and_turns_the_believed_pose():
    truth = _view()
    offsets, angles = [], []
    rng = np.random.default_rng(1)
    for _ in range(400):
        believed = misplaced_camera(truth, 0.02, 2.0, rng)
        offsets.append(believed.T_w_c[:3, 3] - truth.T_w_c[:3, 3])
        angles.append(np.rad2deg(angle_between_rotations(believed.T_w_c[:3, :3], truth.T_w_c[:3, :3])))
        np.testing.assert_allclose(believed.T_w_c[:3, :3] @ believed.T_w_c[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.std(np.array(offsets)) == pytest.approx(0.02, rel=0.1)
    # |N(0, σ)| has mean σ·sqrt(2/π)
    assert np.mean(angles) == pytest.approx(2.0 * np.sqrt(2 / np.pi), rel=0.1)
    assert np.array_equal(truth.depth, _view().depth)  # the view itself is untouched


def test_sensor_noise_is_drawn_from_the_seed():
    first = with_sensor_noise([_view(), _view()], 0.005, 0.01, 1.0, np.random.default_rng([7, 2]))
    again = with_sensor_noise([_view(), _view()], 0.005, 0.01, 1.0, np.random.default_rng([7, 2]))
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a.depth, b.depth) and np.array_equal(a.T_w_c, b.T_w_c)
    assert not np.array_equal(first[0].T_w_c, first[1].T_w_c)


def test_perturbation_changes_only_the_simulated_object(scene, task_config, stages):
    env = make_env(scene, task_config.robot, stages.sim)
    body = env.object_body_id
    mass, inertia, ipos = (env.mj_model.body_mass[body], env.mj_model.body_inertia[body].copy(),
                           env.mj_model.body_ipos[body].copy())
    qpos = env.mj_data.qpos.copy()
    perturb_object(env, PerturbationOptions(mass_scale=1.3, com_offset_m=(0.1, 0.0, -0.02), friction=0.4))
    model = env.mj_model
    assert model.body_mass[body] == pytest.approx(1.3 * mass)
    np.testing.assert_allclose(model.body_inertia[body], 1.3 * inertia)
    np.testing.assert_allclose(model.body_ipos[body], ipos + np.array([0.1, 0.0, -0.02]))
    pads = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"gripper{r}_right_{side}_fingerpad_collision")
            for r in range(len(env.robots)) for side in ("left", "right")]
    geoms = [*np.flatnonzero(model.geom_bodyid == body), *pads]
    assert min(pads) >= 0 and np.all(model.geom_friction[geoms, 0] == 0.4)  # both sides of a finger contact
    assert not model.geom_priority.any()  # the contacts' stiffness still mixes both geoms'
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert floor < 0 or model.geom_friction[floor, 0] != 0.4
    np.testing.assert_array_equal(env.mj_data.qpos, qpos)  # the state is where the reset left it
    assert scene.object.mass == pytest.approx(mass)  # the model the planner keeps is nominal


def test_nominal_perturbation_leaves_the_model_alone(scene, task_config, stages):
    env = make_env(scene, task_config.robot, stages.sim)
    before = env.mj_model.body_mass.copy(), env.mj_model.geom_priority.copy()
    perturb_object(env, PerturbationOptions())
    np.testing.assert_array_equal(env.mj_model.body_mass, before[0])
    np.testing.assert_array_equal(env.mj_model.geom_priority, before[1])


def test_load_shares_split_the_summed_lift():
    monitor = Monitor(3)
    assert monitor.load_shares(2) == ()
    monitor.lift_sums = {0: 30.0, 1: 10.0}
    assert monitor.load_shares(3) == pytest.approx((0.75, 0.25, 0.0))


def test_a_top_too_sparse_to_outline_is_a_stage_failure():
    """Depth noise of 2 cm left one up-facing point on a table top: a failed episode, not a crash."""
    points = np.array([[0.0, 0.0, 0.75], [0.1, 0.0, 0.4], [0.2, 0.0, 0.3]])
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    with pytest.raises(StageFailure, match="too few to outline"):
        top_slab(points, normals)
