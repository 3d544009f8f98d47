"""Stage 1 floor routes around the object and parked robots."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.errors import StageFailure
from collabot.planning.base_route import FOOTPRINT_RADIUS, FloorObstacles, plan_floor_route

TABLE = np.array([[0.0, 0.0, 0.6, 0.4, 0.0]])


def test_clearance_of_a_box_and_a_disc():
    obstacles = FloorObstacles(TABLE, np.array([[2.0, 0.0, 0.5]]))
    values = obstacles.clearance(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.4], [3.0, 0.0]]))
    np.testing.assert_allclose(values, [-0.4, 0.4, 1.0, 0.5])


def test_route_goes_around_the_table_and_keeps_clearance():
    obstacles = FloorObstacles(TABLE, np.zeros((0, 3)))
    route = plan_floor_route(np.array([-2.0, 0.0]), np.array([2.0, 0.1]), obstacles)
    np.testing.assert_allclose(route[0], [-2.0, 0.0])
    np.testing.assert_allclose(route[-1], [2.0, 0.1])
    assert np.all(obstacles.clearance(route) >= FOOTPRINT_RADIUS)
    length = np.sum(np.linalg.norm(np.diff(route, axis=0), axis=1))
    assert 4.0 < length < 5.5  # around the table, not a wandering grid path
    again = plan_floor_route(np.array([-2.0, 0.0]), np.array([2.0, 0.1]), obstacles)
    np.testing.assert_array_equal(route, again)


def test_blocked_goal_is_a_stage1_failure():
    obstacles = FloorObstacles(TABLE, np.array([[2.0, 0.0, 0.5]]))
    with pytest.raises(StageFailure) as failure:
        plan_floor_route(np.array([-2.0, 0.0]), np.array([2.3, 0.0]), obstacles)
    assert failure.value.category == "planning_stage1"
