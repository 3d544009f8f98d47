"""Kinematics on the simulated model: Jacobian vs finite differences, base frames, IK, collisions."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from collabot.planning.context import PlanningContext
from collabot.planning.ik import pose_error, solve_ik
from collabot.sim.env import make_env

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ctx(scene, task_config, stages):
    return PlanningContext.from_env(make_env(scene, task_config.robot, stages.sim))


def test_site_jacobian_matches_finite_differences(ctx):
    kin = ctx.robots[0]
    q = ctx.q_home[0] + np.r_[0.1, -0.2, 0.3, 0.05 * np.arange(6)]
    kin.set(ctx.data, q)
    J = kin.jacobian(ctx.data)
    T0 = kin.site_pose(ctx.data)
    eps = 1e-6
    for j in range(kin.num_joints):
        dq = np.zeros(kin.num_joints)
        dq[j] = eps
        kin.set(ctx.data, q + dq)
        numeric = pose_error(kin.site_pose(ctx.data), T0) / eps
        np.testing.assert_allclose(J[:, j], numeric, atol=1e-4)


def test_base_world_pose_and_joints_invert_each_other(ctx):
    for q_base in (np.array([0.3, -0.5, 0.7]), np.array([1.0, 2.0, -2.0])):
        world = ctx.base_world(0, q_base)
        np.testing.assert_allclose(ctx.base_joints(0, world), q_base, atol=1e-9)
        pivot = ctx.pivot_world(0, q_base)
        np.testing.assert_allclose(ctx.base_joints_at_pivot(0, pivot, world[2]), q_base, atol=1e-9)
    # base_world agrees with MuJoCo's forward kinematics of the base body
    kin = ctx.robots[0]
    q = ctx.q_home[0].copy()
    q[:3] = [0.4, -0.3, 0.9]
    kin.set(ctx.data, q)
    body = mujoco.mj_name2id(ctx.model, mujoco.mjtObj.mjOBJ_BODY, "mobilebase0_base")
    np.testing.assert_allclose(ctx.base_world(0, q[:3])[:2], ctx.data.xpos[body][:2], atol=1e-9)


def test_ik_reaches_a_reachable_pose(ctx):
    kin = ctx.robots[0]
    q_target = ctx.q_home[0] + np.r_[0.2, 0.1, 0.2, 0.1, -0.2, 0.2, 0.1, 0.1, 0.1]
    kin.set(ctx.data, q_target)
    target = kin.site_pose(ctx.data)
    result = solve_ik(kin, ctx.data, target, ctx.q_home[0])
    assert result.converged and result.position_error < 1e-3 and result.rotation_error < 1e-2


def test_collision_check_sees_a_robot_inside_the_table(ctx, scene):
    q = ctx.q_home.copy()
    assert ctx.collisions(q, scene.T_w_init, grasping=False) == []
    q[0, :3] = ctx.base_joints_at_pivot(0, scene.T_w_init[:2, 3], 0.0)
    assert ctx.collisions(q, scene.T_w_init, grasping=False)
