"""Expert demonstrations (recording, files) and the closed-loop policy rollout, on real physics."""

from __future__ import annotations

from dataclasses import replace

import h5py
import numpy as np
import pytest
import torch

from collabot.baselines.demonstrations import (
    CONTROL_HZ,
    Demonstration,
    DemoRecorder,
    action_layout,
    action_vector,
    demonstration_bytes,
    observation,
    read_demonstrations,
    split_action,
    state_layout,
    training_arrays,
    write_demonstrations,
)
from collabot.baselines.diffusion_policy import DiffusionPolicyConfig
from collabot.baselines.options import DiffusionTrainingOptions
from collabot.baselines.policy_rollout import judged_record, policy_rollout
from collabot.baselines.task_policy import policy_function, train_on_demonstrations
from collabot.errors import ArtifactError
from collabot.perception.options import PerceptionOptions
from collabot.pipeline.options import StageOptions
from collabot.pipeline.summary import judge
from collabot.robots.kinematics import RobotKinematics
from collabot.robots.trajectory import SAMPLE_RATE_HZ, JointTrajectory
from collabot.scene import sample_scene
from collabot.scene.options import TaskConfig
from collabot.sim.env import make_env
from collabot.sim.rollout import rollout

SCRIPT_S = 4.0


def scripted_motion(q0: np.ndarray) -> JointTrajectory:
    """Four seconds of every robot driving forward, turning and swinging two arm joints while its
    gripper closes half-way and opens again (no object contact): a short, smooth demonstration."""
    times = np.arange(int(SCRIPT_S * SAMPLE_RATE_HZ) + 1) / SAMPLE_RATE_HZ
    tau = times / SCRIPT_S
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    delta = np.zeros(q0.shape[1])
    delta[[0, 2, 3, 5]] = [0.15, 0.2, 0.3, -0.2]
    q = q0[None] + s[:, None, None] * delta[None, None]
    grip = np.repeat((0.5 * np.sin(np.pi * tau))[:, None], len(q0), axis=1)
    phase = np.zeros(len(times), dtype=int)
    phase[-1] = 1
    return JointTrajectory(times, q, grip, phase, ("approach", "settle", "lift", "move", "lower"))


@pytest.fixture(scope="module")
def short_demo():
    task = TaskConfig(name="short", instruction="Lift the table.")
    stages = StageOptions(perception=PerceptionOptions(source="mesh"))
    scene = sample_scene(task, seed=3)

    def fresh_env():
        return make_env(scene, task.robot, stages.sim)

    env = fresh_env()
    q0 = np.array([RobotKinematics(env.mj_model, index).get(env.mj_data) for index in env.robot_indices])
    trajectory = scripted_motion(q0)
    recorder = DemoRecorder(env, scene.T_w_end)
    record = rollout(env, trajectory, on_control=recorder)
    return scene, task, stages, fresh_env, trajectory, record, recorder.demonstration(task.name, scene.seed)


@pytest.mark.slow
def test_recording_does_not_change_the_rollout(short_demo):
    _, _, _, fresh_env, trajectory, recorded, _ = short_demo
    plain = rollout(fresh_env(), trajectory)
    np.testing.assert_array_equal(plain.final_T_w_o, recorded.final_T_w_o)
    assert plain.max_contact_force_n == recorded.max_contact_force_n


@pytest.mark.slow
def test_recorded_actions_are_the_commands_at_the_control_rate(short_demo):
    scene, _, _, _, trajectory, _, demo = short_demo
    num, n = trajectory.q.shape[1:]
    assert demo.steps == int(np.ceil(SCRIPT_S * CONTROL_HZ))
    assert demo.state.shape == (demo.steps, num * (n + 1) + 18) == (demo.steps, len(state_layout(num, n)))
    assert demo.action.shape == (demo.steps, num * (n + 1)) == (demo.steps, len(action_layout(num, n)))
    for k in (0, 7, demo.steps - 1):
        t = k / CONTROL_HZ
        q = np.stack([[np.interp(t, trajectory.times, trajectory.q[:, i, j]) for j in range(n)] for i in range(num)])
        grip = np.array([np.interp(t, trajectory.times, trajectory.grip[:, i]) for i in range(num)])
        np.testing.assert_allclose(demo.action[k], action_vector(q, grip), atol=1e-9)
    # the tracker follows the commands: measured joints within a few millimetres / milliradians
    joints = [i * (n + 1) + j for i in range(num) for j in range(n)]
    assert np.abs(demo.state[5:, joints] - demo.action[5:, joints]).max() < 0.02
    np.testing.assert_allclose(demo.state[:, -9:], np.tile(demo.state[0, -9:], (demo.steps, 1)))  # the goal
    np.testing.assert_allclose(demo.state[0, -9:-6], scene.T_w_end[:3, 3])


@pytest.mark.slow
def test_a_rollout_stopped_by_a_collision_is_judged_a_collision(short_demo):
    """Stopped early, an episode never lifted: its verdict is the check that stopped it."""
    scene, task, stages, _, _, record, _ = short_demo
    crashed = replace(record, max_contact_force_n=5000.0, contact_pair="wall_north–mobilebase0_base")
    assert judge(scene, task, stages, judged_record(crashed, stopped_early=False)).category == "slip_or_drop"
    verdict = judge(scene, task, stages, judged_record(crashed, stopped_early=True))
    assert verdict.category == "collision" and "wall_north" in verdict.reason


def test_actions_split_back_into_joint_targets_and_grips():
    q, grip = np.arange(18.0).reshape(2, 9), np.array([0.25, 1.0])
    q_back, grip_back = split_action(action_vector(q, grip), 2)
    np.testing.assert_array_equal(q_back, q)
    np.testing.assert_array_equal(grip_back, grip)


@pytest.mark.slow
def test_demonstration_files_round_trip(tmp_path, short_demo):
    demo = short_demo[-1]
    other = Demonstration("other", 7, demo.num_robots, demo.state[:10] + 1.0, demo.action[:10] - 1.0)
    path = write_demonstrations(tmp_path / "demos.h5", [demo, other])
    back = read_demonstrations(path)
    assert [(d.task, d.seed, d.num_robots) for d in back] == [("short", demo.seed, demo.num_robots), ("other", 7, 2)]
    np.testing.assert_array_equal(back[0].state, demo.state)
    np.testing.assert_array_equal(back[1].action, other.action)
    assert demonstration_bytes([demo, other]) == path.read_bytes()  # no timestamps: equal data, equal bytes
    np.testing.assert_array_equal(back[0].placement, short_demo[0].base_poses)  # the recorder keeps them
    assert back[1].placement is None
    with pytest.raises(ValueError, match="placement"):
        training_arrays(back)
    arrays, ends = training_arrays([back[0], replace(back[1], placement=back[0].placement)])
    assert ends == [demo.steps, demo.steps + 10] and len(arrays["state"]) == ends[-1]
    # what the policy observes: the state, then every base's placement on every row
    assert arrays["state"].shape[1] == demo.state.shape[1] + 3 * demo.num_robots
    np.testing.assert_array_equal(arrays["state"][-1, -6:], back[0].placement.reshape(-1))


def test_a_file_that_is_not_demonstrations_is_refused_by_name(tmp_path):
    with h5py.File(tmp_path / "other.h5", "w") as file:
        file["x"] = [1, 2]
    with pytest.raises(ArtifactError, match=r"other\.h5"):
        read_demonstrations(tmp_path / "other.h5")
    with pytest.raises(ArtifactError, match=r"missing\.h5"):
        read_demonstrations(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(ArtifactError, match=r"text\.h5"):
        read_demonstrations(tmp_path / "text.h5")


@pytest.mark.slow
def test_a_policy_overfit_on_one_short_demonstration_replays_it_in_simulation(short_demo):
    """DDPM on one 4 s demonstration, then closed loop in a fresh environment: the robots retrace it."""
    _, _, _, fresh_env, trajectory, _, demo = short_demo
    torch.set_num_threads(1)
    options = DiffusionPolicyConfig(down_dims=[32, 64], diffusion_step_embed_dim=32, num_inference_steps=100,
                                    sampler="ddpm")
    # full batches of the 33 windows; ~1200 steps is where this network's samples become exact
    # (at 300 steps the loss is already low, 0.03, but the samples still miss by a third of the range)
    training = DiffusionTrainingOptions(epochs=1200, batch_size=64, lr=1e-2, warmup_steps=20, ema_decay=0.9,
                                        device="cpu")
    policy, summary = train_on_demonstrations([demo], options, training)
    assert summary.losses[-1] < 0.02 * summary.losses[0]
    env = fresh_env()
    states = []
    act = policy_function(policy, seed=0)

    def logged(history: np.ndarray) -> np.ndarray:
        states.append(history[-1])
        return act(observation(history, demo.placement))

    _, stopped = policy_rollout(env, logged, short_demo[0].T_w_end, SCRIPT_S, options.obs_horizon)
    assert not stopped
    num, n = trajectory.q.shape[1:]
    joints = [i * (n + 1) + j for i in range(num) for j in range(n)]
    final = np.concatenate([RobotKinematics(env.mj_model, index).get(env.mj_data) for index in env.robot_indices])
    # the policy's action lags the demonstration by one control step; the end state is where it went
    np.testing.assert_allclose(final, demo.action[-1, joints], atol=0.03)
    motion = np.abs(demo.action[-1, joints] - demo.action[0, joints]).max()
    assert motion > 0.15  # the demonstration really moves
    for k, state in zip(range(0, demo.steps, options.action_horizon), states, strict=False):
        assert np.abs(state[joints] - demo.state[k, joints]).max() < 0.05, f"query {k}"
