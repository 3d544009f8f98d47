"""Stage 2's OMPL object path: straight when free, around a box when not, clear failures, seeded."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.geometry import make_transform, rotation_about_z, yaw_of
from collabot.planning.base_route import ROOM_HALF
from collabot.planning.footprint import convex_hull, inflate, outline, overlap, place, rectangle
from collabot.planning.object_path import (
    CarryProblem,
    FootprintChecker,
    ObjectPathOptions,
    carry_ends,
    move_length,
    plan_object_path_ompl,
)
from collabot.scene import StaticBox, sample_scene

ROOT = Path(__file__).resolve().parents[1]
CLEARANCE = ObjectPathOptions().clearance_m
CRATE = StaticBox("crate", np.array([0.0, 0.0, 0.3]), np.array([0.2, 0.3, 0.3]))


@pytest.fixture(scope="module")
def table():
    return sample_scene(load_task(ROOT / "configs/tasks/table2.yaml"), seed=3)


def _pose(x: float, yaw: float) -> np.ndarray:
    return make_transform(rotation_about_z(yaw), np.array([x, 0.0, 0.0]))


def _straight_length(T_a: np.ndarray, T_b: np.ndarray) -> float:
    d_yaw = (yaw_of(T_b[:3, :3]) - yaw_of(T_a[:3, :3]) + np.pi) % (2 * np.pi) - np.pi
    return float(np.linalg.norm(T_b[:2, 3] - T_a[:2, 3]) + 0.5 * abs(d_yaw))


def test_overlap_of_rectangles():
    a = rectangle(0.0, 0.0, 1.0, 0.5)
    assert overlap(a, rectangle(1.5, 0.0, 0.6, 0.2))
    assert not overlap(a, rectangle(1.7, 0.0, 0.6, 0.2))
    # apart only along a diagonal axis: the turned rectangle's own normals separate them
    assert not overlap(a, rectangle(1.9, 1.2, 0.6, 0.1, np.pi / 4))
    assert len(convex_hull(np.vstack([a, [[0.0, 0.0]]]))) == 4
    assert np.all(np.abs(inflate(a, 0.2)).max(axis=0) >= [1.2, 0.7])


def test_straight_when_nothing_is_in_the_way(table):
    path = plan_object_path_ompl(table, table.lift_m)
    straight = _straight_length(table.T_w_init, table.T_w_end)
    carried = np.concatenate([path.lift[-1:], path.move])  # from the top of the lift
    assert move_length(carried) == pytest.approx(straight, rel=0.01)
    np.testing.assert_allclose(path.move[-1][:3, 3], table.T_w_end[:3, 3] + [0, 0, table.lift_m], atol=1e-9)
    np.testing.assert_allclose(path.lower[-1], table.T_w_end, atol=1e-9)
    assert np.allclose(path.lift[:, :2, 3], table.T_w_init[:2, 3])  # vertical


@pytest.mark.parametrize("space", ["reduced", "constrained"])
def test_path_goes_around_a_box(table, space):
    T_a, T_b = _pose(-1.8, 0.0), _pose(1.8, np.pi / 6)
    path = plan_object_path_ompl((table.object, T_a, T_b, (CRATE,)), 0.1, ObjectPathOptions(space=space))
    # independent check of every waypoint: the exact footprint with the robots' band against the box
    shape = inflate(outline(table.object.parts), CLEARANCE)
    crate = rectangle(0.0, 0.0, 0.2, 0.3)
    for T in path.move:
        placed = place(shape, T[0, 3], T[1, 3], yaw_of(T[:3, :3]))
        assert not overlap(placed, crate)
        assert np.abs(placed).max() <= ROOM_HALF
        np.testing.assert_allclose(T[2, 3], 0.1, atol=1e-9)
        np.testing.assert_allclose(T[2, :3], [0, 0, 1], atol=1e-9)  # level
    steps = np.linalg.norm(np.diff(path.move[:, :2, 3], axis=0), axis=1)
    assert steps.max() <= ObjectPathOptions().step_m + 1e-9
    assert move_length(path.move) > _straight_length(T_a, T_b) + 0.5


def test_goal_inside_an_obstacle_fails_at_once(table):
    started = time.perf_counter()
    with pytest.raises(StageFailure, match="goal pose collides with obstacle crate") as failure:
        plan_object_path_ompl((table.object, _pose(-1.8, 0.0), _pose(0.0, 0.0), (CRATE,)), 0.1)
    assert failure.value.category == "planning_stage2"
    assert time.perf_counter() - started < 1.0


def test_no_path_names_the_budget(table):
    barrier = StaticBox("barrier", np.array([0.0, 0.0, 0.5]), np.array([0.1, ROOM_HALF, 0.5]))
    options = ObjectPathOptions(time_budget_s=0.3)
    with pytest.raises(StageFailure, match=r"within the planning budget \(0.30 s"):
        plan_object_path_ompl((table.object, _pose(-2.0, 0.0), _pose(2.0, 0.0), (barrier,)), 0.1, options)


def test_seeded_paths_repeat(table):
    """The iteration count ends the search, not the clock: a search here takes 0.6-1.1 s, so the
    default 1 s cap would make the test depend on the machine's load (it failed on Python 3.12)."""
    problem = (table.object, _pose(-1.8, 0.0), _pose(1.8, np.pi / 6), (CRATE,))
    options = ObjectPathOptions(seed=7, time_budget_s=60.0)
    first = plan_object_path_ompl(problem, 0.1, options)
    second = plan_object_path_ompl(problem, 0.1, options)
    np.testing.assert_array_equal(first.move, second.move)


def test_a_goal_beside_furniture_is_reached_from_a_staging_pose(table):
    """The goal is 10 cm from a box, inside the robots' clearance band: the path reaches a clear
    staging pose and then goes straight in; a goal that overlaps the box itself still fails."""
    extent = outline(table.object.parts)[:, 0].max()
    box = StaticBox("cabinet", np.array([1.0 + extent + 0.1 + 0.3, 0.0, 0.4]), np.array([0.3, 0.6, 0.4]))
    goal = _pose(1.0, 0.0)
    path = plan_object_path_ompl((table.object, _pose(-1.0, 0.0), goal, (box,)), 0.1,
                                 ObjectPathOptions(clearance_m=0.3, step_m=0.02))
    np.testing.assert_allclose(path.move[-1][:2, 3], goal[:2, 3], atol=1e-9)
    # the last stretch is straight: every waypoint near the goal lies on the line into it
    near = path.move[[np.linalg.norm(T[:2, 3] - goal[:2, 3]) < 0.1 for T in path.move]]
    assert len(near) >= 3
    directions = (near[:, :2, 3] - goal[:2, 3]) / np.maximum(np.linalg.norm(near[:, :2, 3] - goal[:2, 3], axis=1),
                                                             1e-9)[:, None]
    assert np.ptp(directions[:-1], axis=0).max() < 1e-6
    inside = StaticBox("cabinet", np.array([1.0 + extent - 0.05 + 0.3, 0.0, 0.4]), np.array([0.3, 0.6, 0.4]))
    with pytest.raises(StageFailure, match="cabinet: the object itself would stand in it"):
        plan_object_path_ompl((table.object, _pose(-1.0, 0.0), goal, (inside,)), 0.1,
                              ObjectPathOptions(clearance_m=0.3))


def test_a_start_beside_furniture_leaves_in_a_straight_line_to_a_departure_pose(table):
    """The object starts 10 cm from a box, inside the robots' clearance band (where IK stood the
    team, clear of it): the path leaves straight to a clear departure pose, then plans on; a start
    that overlaps the box still fails and says so."""
    extent = outline(table.object.parts)[:, 0].max()
    box = StaticBox("cabinet", np.array([-1.0 - extent - 0.1 - 0.3, 0.0, 0.4]), np.array([0.3, 0.6, 0.4]))
    start, goal = _pose(-1.0, 0.0), _pose(1.0, 0.0)
    options = ObjectPathOptions(clearance_m=0.3, step_m=0.02)
    ends = carry_ends(CarryProblem(table.object, start, goal, (box,)), options)
    assert ends.initial is not None and ends.checker.hit(*ends.start) is None
    path = plan_object_path_ompl((table.object, start, goal, (box,)), 0.1, options)
    assert np.linalg.norm(path.move[0][:2, 3] - start[:2, 3]) <= options.step_m + 1e-9  # one step on
    np.testing.assert_allclose(path.move[-1][:2, 3], goal[:2, 3], atol=1e-9)
    near = path.move[[np.linalg.norm(T[:2, 3] - start[:2, 3]) < 0.1 for T in path.move]]
    directions = (near[:, :2, 3] - start[:2, 3]) / np.linalg.norm(near[:, :2, 3] - start[:2, 3], axis=1)[:, None]
    assert len(near) >= 3 and np.ptp(directions, axis=0).max() < 1e-6
    outline_only = FootprintChecker([outline(table.object.parts)], (box,))
    assert all(outline_only.hit(T[0, 3], T[1, 3], yaw_of(T[:3, :3])) is None for T in path.move)
    inside = StaticBox("cabinet", np.array([-1.0 - extent + 0.05 - 0.3, 0.0, 0.4]), np.array([0.3, 0.6, 0.4]))
    with pytest.raises(StageFailure, match=r"start pose collides with obstacle cabinet .*no departure pose"):
        carry_ends(CarryProblem(table.object, start, goal, (inside,)), options)


def test_a_goal_blocked_by_one_robots_place_names_that_robot(table):
    """The carried formation's pieces say whom they belong to: a box where robot 1's base would
    stand at the goal blames robot 1 alone (the planner then skips sets holding its grasp); a box
    on the object's own goal blames no robot, since no grasp set can help."""
    extent = outline(table.object.parts)[:, 0].max()
    base = rectangle(extent + 0.5, 0.0, 0.25, 0.25)  # robot 1's base, beyond the object's +x end
    pieces = [outline(table.object.parts), base]
    goal = _pose(1.0, 0.0)
    box = StaticBox("cabinet", np.array([1.0 + extent + 0.5, 0.0, 0.4]), np.array([0.2, 0.2, 0.4]))
    problem = CarryProblem(table.object, _pose(-1.0, 0.0), goal, (box,), pieces, [None, 1])
    with pytest.raises(StageFailure, match="cabinet: robot 1's base or arm would stand in it") as failure:
        carry_ends(problem, ObjectPathOptions(clearance_m=0.3))
    assert failure.value.robots == (1,)
    on_goal = StaticBox("cabinet", np.array([1.0, 0.0, 0.4]), np.array([0.2, 0.2, 0.4]))
    with pytest.raises(StageFailure, match="the object itself would stand in it") as failure:
        carry_ends(problem._replace(obstacles=(on_goal,)), ObjectPathOptions(clearance_m=0.3))
    assert failure.value.robots == ()
