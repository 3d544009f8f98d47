"""The vectorised joint tracker against the control law written out robot by robot, and the
rollout's interpolated commands against the trajectory sampled one step at a time."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from collabot.config import load_task
from collabot.robots.trajectory import JointTrajectory
from collabot.scene import sample_scene
from collabot.sim.env import make_env
from collabot.sim.options import SimOptions
from collabot.sim.rollout import interpolated_commands
from collabot.sim.tracking import ROBOTIQ_CLOSED, JointTracker, TrackingGains

ROOT = Path(__file__).parents[1]


def test_interpolated_commands_sample_the_trajectory_at_every_step():
    rng = np.random.default_rng(4)
    times = np.cumsum(np.r_[0.0, rng.uniform(0.01, 0.2, 59)])
    trajectory = JointTrajectory(times, rng.normal(size=(60, 3, 9)), rng.random((60, 3)), np.zeros(60, int), ("a",))
    dt = 0.002
    steps = int(np.ceil(times[-1] / dt))
    segment, q, grip = interpolated_commands(trajectory, steps, dt)
    assert q.shape == (steps, 3, 9) and grip.shape == (steps, 3)
    t = np.arange(steps) * dt
    for joint in (0, 4, 8):
        np.testing.assert_allclose(q[:, 1, joint], np.interp(t, times, trajectory.q[:, 1, joint]), atol=1e-12)
    np.testing.assert_allclose(grip[:, 2], np.interp(t, times, trajectory.grip[:, 2]), atol=1e-12)
    assert np.all(times[segment] <= t) and np.all(t < times[segment + 1])


@pytest.mark.slow  # a robosuite model
def test_the_tracker_writes_each_robots_control_law():
    task = load_task(ROOT / "configs/tasks/table3.yaml")
    env = make_env(sample_scene(task, 2), task.robot, SimOptions())
    model, data = env.mj_model, env.mj_data
    for _ in range(20):
        mujoco.mj_step(model, data)
    tracker = JointTracker(env)
    rng = np.random.default_rng(0)
    payload = rng.normal(size=(3, 3)) * 20
    tracker.update_dynamics(payload)
    q_des = data.qpos[tracker.command_qpos] + rng.normal(scale=0.05, size=(3, 9))
    qd_des, grip, g = rng.normal(scale=0.1, size=(3, 9)), np.array([0.0, 0.5, 1.0]), TrackingGains()
    tracker.apply(q_des, qd_des, grip, 0.002)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, mass, data.qM)
    jacp = np.zeros((3, model.nv))

    def address(kind, names):
        return [mujoco.mj_name2id(model, kind, n) for n in names]

    for i, robot in enumerate(env.robot_indices):
        joints = address(mujoco.mjtObj.mjOBJ_JOINT, robot.arm_joints)
        qa, va = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
        error = q_des[i, 3:] - data.qpos[qa]
        integral = np.clip(error * 0.002, -g.integral_limit, g.integral_limit)
        acc = g.arm_kp * error + g.arm_kd * (qd_des[i, 3:] - data.qvel[va]) + g.arm_ki * integral
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, robot.grip_site)
        mujoco.mj_jacSite(model, data, jacp, None, site)
        torque = mass[np.ix_(va, va)] @ acc + data.qfrc_bias[va] + jacp[:, va].T @ payload[i]
        np.testing.assert_allclose(data.ctrl[address(mujoco.mjtObj.mjOBJ_ACTUATOR, robot.arm_actuators)], torque,
                                   rtol=1e-12, atol=1e-9)
        base = address(mujoco.mjtObj.mjOBJ_JOINT, robot.base_joints)
        base_error = q_des[i, :3] - data.qpos[model.jnt_qposadr[base]]
        base_command = qd_des[i, :3] + g.base_kp * base_error + g.base_ki * np.clip(base_error * 0.002, -0.01, 0.01)
        np.testing.assert_allclose(data.ctrl[address(mujoco.mjtObj.mjOBJ_ACTUATOR, robot.base_actuators)],
                                   base_command, rtol=1e-12)
        fingers = address(mujoco.mjtObj.mjOBJ_ACTUATOR, robot.gripper_actuators)
        np.testing.assert_array_equal(data.ctrl[fingers], ROBOTIQ_CLOSED * grip[i])
