"""The interaction wrench: what the closed chain exerts through the object without moving it."""

from __future__ import annotations

import numpy as np

from collabot.sim.interaction import grasp_matrix, interaction_projector, interaction_wrenches

WEIGHT = 50.0


def lift(force: float, torque_y: float = 0.0) -> np.ndarray:
    return np.array([0.0, 0.0, force, 0.0, torque_y, 0.0])


def test_a_squeeze_is_all_interaction_and_an_even_lift_none_of_it():
    points = np.array([[-0.5, 0.0, 0.7], [0.5, 0.0, 0.7]])
    squeeze = np.array([30.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    wrenches = np.array([lift(WEIGHT / 2) + squeeze, lift(WEIGHT / 2) - squeeze])
    np.testing.assert_allclose(interaction_wrenches(wrenches, points), [squeeze, -squeeze], atol=1e-9)


def test_the_lever_rule_split_is_load_not_interaction():
    # the centre of mass at x = 0, nearer robot 0: it carries three quarters, no wrist holds a torque
    points = np.array([[-0.2, 0.0, 0.7], [0.6, 0.0, 0.7]])
    wrenches = np.array([lift(0.75 * WEIGHT), lift(0.25 * WEIGHT)])
    assert np.abs(interaction_wrenches(wrenches, points)).max() < 0.05 * WEIGHT


def test_one_robot_lifting_everything_with_its_wrist_pushes_against_the_other():
    # centred mass, robot 0 carries all of it and twists its wrist to keep it level
    points = np.array([[-0.5, 0.0, 0.7], [0.5, 0.0, 0.7]])
    wrenches = np.array([lift(WEIGHT, torque_y=-0.5 * WEIGHT), np.zeros(6)])
    internal = interaction_wrenches(wrenches, points)
    np.testing.assert_allclose(np.abs(internal[:, 2]), WEIGHT / 2, rtol=0.05)


def test_opposite_wrist_twists_are_all_interaction():
    points = np.array([[-0.5, 0.0, 0.7], [0.5, 0.0, 0.7], [0.0, 0.8, 0.7]])
    twist = np.array([0.0, 0.0, 0.0, 3.0, 0.0, 0.0])
    wrenches = np.array([twist, -twist, np.zeros(6)])
    np.testing.assert_allclose(interaction_wrenches(wrenches, points), wrenches, atol=1e-9)


def test_the_interaction_part_does_no_work_on_the_object_and_projects_once():
    rng = np.random.default_rng(0)
    points = rng.uniform(-1.0, 1.0, (4, 3))
    wrenches = rng.normal(0.0, 20.0, (4, 6))
    internal = interaction_wrenches(wrenches, points)
    np.testing.assert_allclose(grasp_matrix(points) @ internal.ravel(), 0.0, atol=1e-9)
    projector = interaction_projector(points)
    np.testing.assert_allclose(projector @ projector, projector, atol=1e-9)
    # the net wrench the robots put on the object is the load part's alone
    load = wrenches - internal
    np.testing.assert_allclose(grasp_matrix(points) @ load.ravel(), grasp_matrix(points) @ wrenches.ravel())
