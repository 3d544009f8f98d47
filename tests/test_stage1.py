"""Stage 1 with OMPL: the base's SE(2) route round obstacles and the arm's joint-space path."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.pipeline.options import StageOptions
from collabot.planning.base_route import CLEARANCE, FOOTPRINT_RADIUS, FloorObstacles
from collabot.planning.context import PlanningContext
from collabot.planning.stage1 import Stage1Options, plan_arm_path_ompl, plan_base_path_ompl
from collabot.scene import sample_scene
from collabot.sim.env import make_env

TABLE = FloorObstacles(np.array([[0.0, 0.0, 0.6, 0.4, 0.0]]), np.zeros((0, 3)))
START, GOAL = np.array([-2.0, 0.0, 0.0]), np.array([2.0, 0.1, 0.5])


class FlatBase:
    """A base whose joints are its pivot's world (x, y, heading): the floor geometry alone, no model."""

    base_mounts = np.zeros((1, 3))

    def pivot_world(self, i: int, q_base: np.ndarray) -> np.ndarray:
        return np.asarray(q_base[:2], dtype=float)

    def base_joints_at_pivot(self, i: int, pivot_xy: np.ndarray, yaw: float) -> np.ndarray:
        return np.array([pivot_xy[0], pivot_xy[1], yaw])


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())


def test_base_path_goes_round_the_table_with_clearance():
    path = plan_base_path_ompl(FlatBase(), 0, START, GOAL, TABLE)
    np.testing.assert_allclose(path[0], START)
    np.testing.assert_allclose(path[-1], GOAL)
    assert np.all(TABLE.clearance(path[:, :2]) >= FOOTPRINT_RADIUS + CLEARANCE)
    assert np.linalg.norm(GOAL[:2] - START[:2]) + 0.3 < _length(path) < 5.5
    assert np.max(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)) <= 0.05 + 1e-9
    assert np.max(np.abs(np.diff(path[:, 2]))) < 0.1  # the heading turns continuously


def test_base_path_is_straight_when_nothing_is_in_the_way():
    path = plan_base_path_ompl(FlatBase(), 0, START, np.array([-2.0, 2.0, 0.2]), TABLE)
    assert _length(path) == pytest.approx(2.0)


def test_unwrapped_goal_heading_is_reached_continuously():
    goal = GOAL + np.array([0.0, 0.0, 2 * np.pi])
    path = plan_base_path_ompl(FlatBase(), 0, START, goal, TABLE)
    assert path[-1, 2] == goal[2]
    assert np.max(np.abs(np.diff(path[:, 2]))) < 0.2


def test_blocked_goal_fails_at_once():
    obstacles = FloorObstacles(TABLE.boxes, np.array([[2.0, 0.0, 0.5]]))
    started = time.perf_counter()
    with pytest.raises(StageFailure, match="goal pose is blocked") as failure:
        plan_base_path_ompl(FlatBase(), 0, START, np.array([2.3, 0.0, 0.0]), obstacles)
    assert failure.value.category == "planning_stage1"
    assert time.perf_counter() - started < 0.1


def test_unreachable_goal_names_the_budget():
    walled = FloorObstacles(np.array([[0.0, 0.0, 0.1, 4.0, 0.0]]), np.zeros((0, 3)))  # a wall across the room
    with pytest.raises(StageFailure, match="within the planning budget"):
        plan_base_path_ompl(FlatBase(), 0, START, GOAL, walled, Stage1Options(time_budget_s=0.2, iterations=100))


def test_base_path_is_deterministic_for_a_seed():
    a, b = (plan_base_path_ompl(FlatBase(), 0, START, GOAL, TABLE, Stage1Options(seed=7)) for _ in range(2))
    np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_arm_path_round_the_table_is_collision_free():
    task = load_task(Path(__file__).resolve().parents[1] / "configs/tasks/table2.yaml")
    scene = sample_scene(task, 3)
    ctx = PlanningContext.from_env(make_env(scene, task.robot, StageOptions().sim))
    q = ctx.q_home.copy()
    q[0, :3] = ctx.base_joints_at_pivot(0, np.array([-1.1, 0.0]), 0.0)  # parked facing the table
    goal = np.r_[q[0, :3], 1.67, 0.6, 0.05, -0.46, 0.82, 0.3]
    straight = [q.copy() for _ in range(30)]
    for s, q_s in zip(np.linspace(0.0, 1.0, 30), straight, strict=True):
        q_s[0] = (1 - s) * q[0] + s * goal
    assert any(ctx.collisions(q_s, scene.T_w_init, grasping=False) for q_s in straight)  # a search is needed
    path = plan_arm_path_ompl(ctx, q, 0, goal, scene.T_w_init)
    np.testing.assert_allclose(path[-1, 0], goal)
    np.testing.assert_array_equal(path[:, 1], np.repeat(q[1][None], len(path), axis=0))
    np.testing.assert_array_equal(path[:, 0, :3], np.repeat(q[0, :3][None], len(path), axis=0))
    assert not any(ctx.collisions(q_k, scene.T_w_init, grasping=False) for q_k in path)
    assert np.max(np.abs(np.diff(path[:, 0, 3:], axis=0))) <= 0.1 + 1e-9


def test_stage1_leaves_out_only_the_orders_a_robot_at_home_blocks():
    """Three robots: robot 0's goal is where robot 1 waits at home, robot 2 blocks no one. The
    paper's order comes first as ever; of the others only those that move robot 1 before robot 0
    are tried (the rest would find robot 0's goal blocked at once)."""
    from types import SimpleNamespace

    from collabot.planning.floor_obstacles import OTHER_ROBOT_RADIUS
    from collabot.planning.plan import stage1_orders

    class Team(FlatBase):
        robots = [None] * 3
        q_home = np.array([[-3.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 3.0, 0.0]])

    goals = np.array([[1.2, 0.1, 0.0], [-1.0, -2.0, 0.0], [2.0, 2.5, 0.0]])
    configs = [SimpleNamespace(robot=i, q_pregrasp=goals[i]) for i in range(3)]
    orders = list(stage1_orders(Team(), configs, Team.q_home))
    assert orders[0] == (0, 1, 2)
    assert orders[1:] == [(1, 0, 2), (1, 2, 0), (2, 1, 0)]
    # robot 2's goal beside robot 1's home too: 1 goes before both
    goals[2] = [1.0, 0.9, 0.0]
    assert list(stage1_orders(Team(), configs, Team.q_home))[1:] == [(1, 0, 2), (1, 2, 0)]
    # a clearance of exactly what a route needs does not block
    goals[0] = [1.0 + FOOTPRINT_RADIUS + CLEARANCE + OTHER_ROBOT_RADIUS, 0.0, 0.0]
    assert list(stage1_orders(Team(), configs, Team.q_home)) == [(0, 1, 2), (1, 0, 2), (1, 2, 0)]  # robot 2 still waits


def test_robots_waiting_on_each_others_goals_first_make_way():
    """Two robots swapping sides of the table: each waits at home on the other's goal, so no order
    can work. ``make_way`` drives each out to a holding spot clear of every goal, after which
    every order is open; with no robot in another's way it has nothing to do."""
    from types import SimpleNamespace

    from collabot.planning.plan import blocking_starts, make_way, stage1_orders

    class Pair(FlatBase):
        robots = [None] * 2
        base_mounts = np.zeros((2, 3))
        q_home = np.array([[-1.5, 0.0, 0.0], [1.5, 0.0, np.pi]])

    scene = sample_scene(load_task(Path(__file__).resolve().parents[1] / "configs/tasks/table2.yaml"), 0)
    ctx = Pair()
    configs = [SimpleNamespace(robot=0, q_pregrasp=np.array([1.5, 0.2, np.pi])),
               SimpleNamespace(robot=1, q_pregrasp=np.array([-1.5, -0.2, 0.0]))]
    assert blocking_starts(ctx, configs, ctx.q_home) == {0: {1}, 1: {0}}
    assert list(stage1_orders(ctx, configs, ctx.q_home)) == [(0, 1)]
    builder = make_way(ctx, scene, configs)
    assert builder is not None
    assert blocking_starts(ctx, configs, builder.q_last) == {0: set(), 1: set()}
    assert list(stage1_orders(ctx, configs, builder.q_last)) == [(0, 1), (1, 0)]
    trajectory = builder.build()
    assert trajectory.phase_names[:2] == ("make_way_0", "make_way_1")
    apart = [FloorObstacles(np.zeros((0, 5)), np.array([[*q[1, :2], 0.45]])).nearest(q[0, :2])[0]
             for q in trajectory.q]
    assert min(apart) >= FOOTPRINT_RADIUS + CLEARANCE - 1e-6  # never through the other robot
    configs[1].q_pregrasp = np.array([-1.5, -1.5, 0.0])
    configs[0].q_pregrasp = np.array([1.5, 1.5, np.pi])
    assert make_way(ctx, scene, configs) is None
