"""The closed-chain reactive QP: dampers on a tiny inline robot, closed-chain tracking on TABLE-2."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from collabot.config import load_task
from collabot.geometry import make_transform
from collabot.perception import sample_object_cloud
from collabot.pipeline import steps
from collabot.pipeline.options import StageOptions
from collabot.planning.carry import plan_object_path
from collabot.planning.context import PlanningContext
from collabot.planning.distances import closest_obstacles, place_robots
from collabot.planning.grasp_ik import GraspConfiguration, GraspIKRequest, solve_grasp_configurations
from collabot.planning.neo import (
    ClosedChainQP,
    NeoOptions,
    assemble_step,
    manipulability_gradient,
    timed_object_poses,
    track_object_path,
)
from collabot.robots.geoms import GeomOwners
from collabot.robots.index import RobotIndex
from collabot.robots.kinematics import RobotKinematics
from collabot.scene import sample_scene
from collabot.sim.env import make_env

# A holonomic base (x, y, yaw) with a three-hinge arm, named like robot 0, and a wall 0.4 m in
# front of its tip.
TINY_ROBOT = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <geom name="wall" type="box" pos="1.0 0 0.5" size="0.05 1 0.5"/>
    <body name="object" pos="0 3 0.5">
      <freejoint name="object_joint"/>
      <geom type="box" size="0.1 0.1 0.1" contype="0" conaffinity="0"/>
    </body>
    <body name="mobilebase0_base" pos="0 0 0.2">
      <joint name="mobilebase0_joint_mobile_forward" type="slide" axis="1 0 0"/>
      <joint name="mobilebase0_joint_mobile_side" type="slide" axis="0 1 0"/>
      <joint name="mobilebase0_joint_mobile_yaw" type="hinge" axis="0 0 1"/>
      <geom type="box" size="0.15 0.15 0.1"/>
      <body name="robot0_link1" pos="0 0 0.15">
        <joint name="robot0_joint1" type="hinge" axis="0 0 1" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.04"/>
        <body name="robot0_link2" pos="0 0 0.2">
          <joint name="robot0_joint2" type="hinge" axis="0 1 0" range="-1.2 1.2"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
          <body name="robot0_link3" pos="0.3 0 0">
            <joint name="robot0_joint3" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
            <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.03"/>
            <site name="gripper0_right_grip_site" pos="0.25 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="robot0_torq_j1" joint="robot0_joint1" ctrlrange="-10 10"/>
    <motor name="robot0_torq_j2" joint="robot0_joint2" ctrlrange="-10 10"/>
    <motor name="robot0_torq_j3" joint="robot0_joint3" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
"""
Q_TINY = np.array([0.0, 0.0, 0.0, 0.0, 0.3, -0.3])
DT = 0.02


@pytest.fixture(scope="module")
def tiny() -> PlanningContext:
    model = mujoco.MjModel.from_xml_string(TINY_ROBOT)
    data = mujoco.MjData(model)
    index = RobotIndex.for_robot(0, ("robot0_joint1", "robot0_joint2", "robot0_joint3"))
    kin = RobotKinematics(model, index)
    obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "object_joint")
    return PlanningContext(model, data, [kin], Q_TINY[None].copy(), np.zeros((1, 3)),
                           GeomOwners.from_model(model, 1, obj), int(model.jnt_qposadr[joint]), "tiny")


def _grasp_at_start(ctx: PlanningContext) -> GraspConfiguration:
    """The grip site itself taken as the 'object' (T_o_site = I), so the object path drives the tip."""
    place_robots(ctx, Q_TINY[None])
    T = ctx.robots[0].site_pose(ctx.data)
    return GraspConfiguration(0, 0, Q_TINY.copy(), Q_TINY.copy(), T, np.eye(4), 1.0)


def _min_wall_distance(ctx: PlanningContext, path: np.ndarray) -> float:
    return min(min((p.distance for p in closest_obstacles(ctx, q, 2.0)), default=np.inf) for q in path)


def _straight_at_wall(T_start: np.ndarray, distance: float, speed: float) -> np.ndarray:
    end = make_transform(T_start[:3, :3], T_start[:3, 3] + [distance, 0.0, 0.0])
    return timed_object_poses(np.array([T_start, end]), DT, speed, 1.0)


def test_collision_damper_stops_short_of_the_wall(tiny):
    config = _grasp_at_start(tiny)
    poses = _straight_at_wall(config.T_w_site, 1.0, 0.25)
    assert _min_wall_distance(tiny, Q_TINY[None, None]) > 0.3  # starts outside the dampers' reach
    options = NeoOptions()
    path, info = track_object_path(tiny, [config], Q_TINY[None], poses, DT, options)
    assert _min_wall_distance(tiny, path) > options.obstacle_stop - 0.005
    assert info.blocked and info.blocked[-1] == len(poses) - 1  # the poses past the wall are flagged
    assert np.isfinite(info.min_distance).any()
    # the same command without dampers drives the arm into the wall
    free, _ = track_object_path(tiny, [config], Q_TINY[None], poses, DT, NeoOptions(avoid_obstacles=False))
    assert _min_wall_distance(tiny, free) < 0.0


def test_joint_limit_damper_keeps_joints_within_limits(tiny):
    config = _grasp_at_start(tiny)
    kin = tiny.robots[0]
    # keep pitching the tip about the site's y axis: only the two limited y hinges can do that
    T0 = config.T_w_site
    turn = [make_transform(T0[:3, :3] @ _rot_y(a), T0[:3, 3]) for a in np.linspace(0.0, 3.0, 7)]
    poses = timed_object_poses(np.array(turn), DT, 1.0, 0.8)
    options = NeoOptions(avoid_obstacles=False)
    path, info = track_object_path(tiny, [config], Q_TINY[None], poses, DT, options)
    arm = path[:, 0, 3:]
    assert np.all(arm >= kin.lower[3:] - 1e-9) and np.all(arm <= kin.upper[3:] + 1e-9)
    margin = np.minimum(arm - kin.lower[3:], kin.upper[3:] - arm).min()
    assert margin < options.joint_influence  # the damper, not luck, held the joint
    assert margin > options.joint_stop - 0.01
    assert info.blocked


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_manipulability_gradient_matches_finite_differences(tiny):
    kin = tiny.robots[0]
    q = Q_TINY + np.r_[0.1, -0.2, 0.4, 0.3, 0.2, 0.5]

    def manipulability(q_: np.ndarray) -> tuple[float, np.ndarray]:
        place_robots(tiny, q_[None])
        J = kin.jacobian(tiny.data)
        return manipulability_gradient(J[:3, 3:], J[3:, 3:])

    m, gradient = manipulability(q)
    assert m > 0.0
    eps = 1e-6
    for j in range(3):
        dq = np.zeros(6)
        dq[3 + j] = eps
        numeric = (manipulability(q + dq)[0] - manipulability(q - dq)[0]) / (2 * eps)
        assert gradient[j] == pytest.approx(numeric, abs=1e-6)


def test_cvxpy_and_direct_clarabel_agree(tiny):
    config = _grasp_at_start(tiny)
    q = Q_TINY[None] + [0.3, 0.0, 0.0, 0.0, 0.0, 0.0]  # tip 8 cm from the wall: dampers active
    T_ref = make_transform(config.T_w_site[:3, :3], config.T_w_site[:3, 3] + [0.3, 0.0, 0.0])
    T_next = make_transform(T_ref[:3, :3], T_ref[:3, 3] + [0.01, 0.0, 0.0])
    options = NeoOptions()
    step = assemble_step(tiny, [config], q, T_ref, T_next, DT, options).qp
    assert len(step.limits) > 0
    solutions = [ClosedChainQP(1, 6, options.weights(6), options.slack_weight, options.pairs_per_robot,
                               backend=b).solve(step) for b in ("clarabel", "cvxpy")]
    assert all(s.solved for s in solutions)
    np.testing.assert_allclose(solutions[0].qdot, solutions[1].qdot, atol=1e-5)
    np.testing.assert_allclose(solutions[0].slack, solutions[1].slack, atol=1e-5)


def test_timed_object_poses_respect_speed():
    T_end = make_transform(np.eye(3), [1.0, 0.0, 0.0])
    poses = timed_object_poses(np.array([np.eye(4), T_end]), 0.05, 0.2, 1.0)
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert len(poses) == 101 and np.all(steps <= 0.2 * 0.05 + 1e-12)
    np.testing.assert_allclose(poses[-1], T_end)


@pytest.mark.slow
def test_closed_chain_tracking_on_table2():
    task = load_task(Path("configs/tasks/table2.yaml"))
    stages = StageOptions()
    scene = sample_scene(task, 3)
    cloud = sample_object_cloud(scene.object, scene.T_w_init, 6000, 0.002, np.random.default_rng(0))
    com = scene.object.center_of_mass
    candidates = steps.propose_candidates(scene, cloud, stages.grasping, task.num_candidates)
    selection = steps.choose_grasps(scene, com, candidates, stages.selection)
    grasps = steps.refine(scene, cloud, com, candidates, selection.labels, stages.grasping)
    ctx = PlanningContext.from_env(make_env(scene, task.robot, stages.sim))
    configs = solve_grasp_configurations(ctx, GraspIKRequest.for_scene(scene, grasps, selection.labels, task.robot,
                                                                    stages.planning))
    configs = sorted(configs, key=lambda c: c.robot)
    segments = plan_object_path(scene.T_w_init, scene.T_w_end, scene.lift_m, 0.05)
    waypoints = np.concatenate([scene.T_w_init[None], segments.lift, segments.move, segments.lower])
    poses = timed_object_poses(waypoints, 0.05, 0.12, np.deg2rad(8.0))
    q_start = np.array([c.q_grasp for c in configs])
    path, info = track_object_path(ctx, configs, q_start, poses, 0.05)
    assert path.shape == (len(poses), 2, 9)
    assert info.closed_chain_position <= 2e-3 and info.closed_chain_rotation <= 1e-2
    assert info.reached(1e-3, 5e-3)
    assert not info.blocked
