"""One floor clearance model for grasp IK and stage 1: what blocks a base is named, IK refuses a
base placement stage 1 could not drive to, and the planner says how many grasp sets it tried."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.perception.options import PerceptionOptions
from collabot.pipeline import steps
from collabot.pipeline.options import StageOptions
from collabot.planning.base_route import FloorObstacles, plan_floor_route
from collabot.planning.context import PlanningContext
from collabot.planning.floor_obstacles import BASE_GOAL_CLEARANCE, CARRIED_BASE_RADIUS_M
from collabot.planning.grasp_ik import GraspIKRequest, solve_grasp_configurations
from collabot.planning.placement import goal_nearest
from collabot.scene import StaticBox, sample_scene
from collabot.sim.env import make_env

ROOT = Path(__file__).resolve().parents[1]
STAGES = StageOptions(perception=PerceptionOptions(source="mesh", num_points=20000))
TABLE = np.array([[0.0, 0.0, 0.6, 0.4, 0.0]])


def test_the_nearest_obstacle_is_named():
    obstacles = FloorObstacles(TABLE, np.array([[2.0, 0.0, 0.45]]), ("the object", "robot 1"))
    assert obstacles.nearest(np.array([1.2, 0.0])) == pytest.approx((0.35, "robot 1"))
    assert obstacles.nearest(np.array([0.0, -0.7])) == pytest.approx((0.3, "the object"))
    assert obstacles.nearest(np.array([-3.9, 0.0]))[1] == "the wall"
    assert FloorObstacles(TABLE, np.zeros((0, 3))).nearest(np.array([0.0, 0.7]))[1] == "box 0"


def test_a_blocked_goal_names_what_blocks_it():
    obstacles = FloorObstacles(TABLE, np.array([[2.0, 0.0, 0.45]]), ("the object", "robot 1"))
    with pytest.raises(StageFailure, match=r"blocked by robot 1 \(clearance 0\.25 m < 0\.55 m\)"):
        plan_floor_route(np.array([-2.0, 0.0]), np.array([2.7, 0.0]), obstacles)


def _table2_selection():
    """TABLE-2 (seed 1) from the mesh cloud: its task, scene, geometric selection, refined grasps and
    the planning context of its model."""
    task = load_task(ROOT / "configs/tasks/table2.yaml")
    scene = sample_scene(task, 1)
    perception = steps.perceive(scene, task.object, task.start, task.robot, STAGES.perception, STAGES.sim)
    candidates = steps.propose_candidates(scene, perception.cloud, STAGES.grasping, task.num_candidates)
    selection = steps.choose_grasps(scene, perception.center_of_mass_o, candidates, STAGES.selection)
    grasps = steps.refine(scene, perception.cloud, perception.center_of_mass_o, candidates, selection.labels,
                          STAGES.grasping)
    return task, scene, selection, grasps, PlanningContext.from_env(make_env(scene, task.robot, STAGES.sim))


@pytest.mark.slow
def test_ik_refuses_a_base_where_stage1_could_not_park_it_and_the_planner_counts_the_sets():
    task, scene, selection, grasps, ctx = _table2_selection()
    request = GraspIKRequest.for_scene(scene, grasps, selection.labels, task.robot, STAGES.planning)
    configs = solve_grasp_configurations(ctx, request)
    pivots = [ctx.pivot_world(c.robot, c.q_pregrasp[:3]) for c in configs]
    assert np.linalg.norm(pivots[0] - pivots[1]) >= BASE_GOAL_CLEARANCE + 0.45  # base to base, as stage 1 needs
    # a crate where robot 0's base stood: no stand-off or heading keeps stage 1's clearance from it
    crate = StaticBox("crate", np.array([*pivots[0], 0.2]), np.array([0.3, 0.3, 0.2]))
    blocked = replace(scene, obstacles=(*scene.obstacles, crate))
    ctx = PlanningContext.from_env(make_env(blocked, task.robot, STAGES.sim))
    with pytest.raises(StageFailure, match=r"robot 0, grasp \d+: base closer than stage 1's 0\.55 m to crate") as ik:
        solve_grasp_configurations(ctx, GraspIKRequest.for_scene(blocked, grasps, selection.labels, task.robot,
                                                                 STAGES.planning))
    assert ik.value.culprits == (configs[0].label,)  # robot 0's grasp alone: the crate is no robot's
    # the same set again holds the failure's grasp: skipped, not tried
    sets = [steps.GraspSet(selection.labels, tuple(grasps))] * 2
    with pytest.raises(StageFailure, match="and the 0 next-best grasp sets tried could not be planned either; "
                                           "1 skipped as they held a failure's grasps") as failure:
        steps.plan(blocked, sets, task.robot, STAGES.planning, STAGES.sim)
    assert failure.value.category == "ik_infeasible" and failure.value.attempts == 1


@pytest.mark.slow
def test_two_grasps_on_one_side_closer_than_two_bases_get_a_base_shifted_sideways():
    """Two pinches on one long side of the table, 0.6-0.8 m apart: straight behind their grips the
    bases would stand closer than stage 1 lets two bases stand; IK shifts one sideways instead."""
    task = load_task(ROOT / "configs/tasks/table2.yaml")
    scene = sample_scene(task, 1)
    perception = steps.perceive(scene, task.object, task.start, task.robot, STAGES.perception, STAGES.sim)
    candidates = steps.propose_candidates(scene, perception.cloud, STAGES.grasping, 20)
    pair = next((a, b) for a in candidates for b in candidates
                if a.grasp.approach @ b.grasp.approach > 0.99 and abs(a.grasp.approach[2]) < 0.1
                and 0.6 <= np.linalg.norm(a.grasp.T_o_g[:2, 3] - b.grasp.T_o_g[:2, 3]) <= 0.8)
    ctx = PlanningContext.from_env(make_env(scene, task.robot, STAGES.sim))
    request = GraspIKRequest.for_scene(scene, [c.grasp for c in pair], tuple(c.label for c in pair), task.robot,
                                       STAGES.planning)
    configs = solve_grasp_configurations(ctx, request)
    pivots = np.array([ctx.pivot_world(c.robot, c.q_pregrasp[:3]) for c in configs])
    assert np.linalg.norm(pivots[0] - pivots[1]) >= BASE_GOAL_CLEARANCE + 0.45
    grips = np.array([c.T_w_site[:2, 3] for c in configs])
    side = grips[1] - grips[0]
    assert np.linalg.norm(pivots[1] - pivots[0]) > np.linalg.norm(side) + 0.1  # spread wider than the grips


@pytest.mark.slow
def test_ik_refuses_a_base_the_carry_would_take_into_a_box_beside_the_goal():
    """The team keeps its formation while carrying: with a box where robot 0's base would stand at
    the goal (its start place moved by the object's floor motion), which stage 2 would refuse, IK
    shifts that base sideways until the carry takes it clear of the box."""
    task, scene, selection, grasps, ctx = _table2_selection()
    configs = solve_grasp_configurations(ctx, GraspIKRequest.for_scene(scene, grasps, selection.labels, task.robot,
                                                                       STAGES.planning))
    assert all(goal_nearest(scene, ctx.pivot_world(c.robot, c.q_grasp[:3]))[0] >= CARRIED_BASE_RADIUS_M
               for c in configs)
    motion = scene.T_w_end @ np.linalg.inv(scene.T_w_init)
    at_goal = (motion @ np.r_[ctx.pivot_world(0, configs[0].q_grasp[:3]), 0.0, 1.0])[:2]
    boxed = replace(scene, obstacles=(*scene.obstacles, StaticBox("goalbox", np.r_[at_goal, 0.2],
                                                                  np.array([0.05, 0.05, 0.2]))))
    assert goal_nearest(boxed, ctx.pivot_world(0, configs[0].q_grasp[:3])) == pytest.approx((-0.05, "goalbox"))
    ctx = PlanningContext.from_env(make_env(boxed, task.robot, STAGES.sim))
    moved = solve_grasp_configurations(ctx, GraspIKRequest.for_scene(boxed, grasps, selection.labels, task.robot,
                                                                      STAGES.planning))
    assert [c.label for c in moved] == [c.label for c in configs]
    pivot = ctx.pivot_world(0, moved[0].q_grasp[:3])
    assert goal_nearest(boxed, pivot)[0] >= CARRIED_BASE_RADIUS_M
    assert np.linalg.norm(pivot - ctx.pivot_world(0, configs[0].q_grasp[:3])) > 0.3  # shifted sideways round it
