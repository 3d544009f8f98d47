"""Which robots a planning failure's report names (the planner's fallback skips their grasps)."""

from __future__ import annotations

from collabot.errors import StageFailure
from collabot.planning.culprits import involving, robots_named


def test_robots_are_read_from_robosuite_geom_names_and_floor_obstacle_names():
    assert robots_named("gripper0_right_right_fingertip_collision–target_back") == (0,)
    assert robots_named("mobilebase1_g0_col–mobilebase2_pedestal_feet_col") == (1, 2)
    assert robots_named("target_top–robot1_forearm_col") == (1,)
    assert robots_named("base closer than stage 1's 0.55 m to robot 3") == (3,)
    assert robots_named("crate") == robots_named("obstacle0") == ()
    assert involving(2, "collision target_top–robot0_forearm_col") == (0, 2)


def test_a_failure_blames_its_robots_grasp_labels():
    failure = StageFailure("ik_infeasible", "x", robots=(0, 2), attempts=1)
    blamed = failure.blaming({0: 7, 1: 3, 2: 5})
    assert blamed.culprits == (5, 7) and blamed.robots == (0, 2) and blamed.attempts == 1
    assert StageFailure("planning_stage2", "y").blaming({0: 7}).culprits == ()
