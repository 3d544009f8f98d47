"""Grasp metrics: hand-calculated cases, ranks, invariances (hypothesis), the DPP re-solve."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from collabot.grasping.grasp import GraspPose
from collabot.grasping.metrics import (
    CarryLoad,
    contact_forces,
    evaluate_grasps,
    grasp_matrix,
    min_singular_value,
    omega,
)


def pinch(x: float, half_thickness: float = 0.015) -> GraspPose:
    """A vertical pinch of a horizontal bar at position x: upper contact pushes down, lower up."""
    contacts = np.array([[x, 0.0, half_thickness], [x, 0.0, -half_thickness]])
    normals = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    return GraspPose(np.eye(4), 2 * half_thickness, contacts, normals)


def test_bar_held_at_both_ends_needs_half_its_weight_per_lower_finger():
    metrics = evaluate_grasps([pinch(-0.5), pinch(0.5)], np.zeros(3), mass=8.0, friction=0.5)
    assert metrics.status == "optimal"
    assert metrics.f_max == pytest.approx(0.5, rel=1e-4)
    assert metrics.omega == pytest.approx(0.0, abs=1e-12)  # normals cancel in force and torque


def test_off_centre_grasps_carry_unequal_loads():
    # grasps at x = -0.2 and x = 0.6 around a CoM at 0: the nearer one carries 3/4 of the weight
    metrics = evaluate_grasps([pinch(-0.2), pinch(0.6)], np.zeros(3), mass=1.0, friction=0.5)
    assert metrics.f_max == pytest.approx(0.75, rel=1e-3)


def test_grasp_matrix_rank_for_degenerate_and_full_contact_sets():
    one = pinch(0.3)
    G1 = grasp_matrix(one.contacts, one.normals, np.zeros(3))
    assert np.linalg.matrix_rank(G1) == 5  # two contacts on one line cannot twist about it
    both = [pinch(-0.3), pinch(0.3)]
    G2 = grasp_matrix(np.concatenate([g.contacts for g in both]), np.concatenate([g.normals for g in both]),
                      np.zeros(3))
    assert np.linalg.matrix_rank(G2) == 6
    degenerate = evaluate_grasps([one], np.zeros(3), 1.0, 0.5)
    assert degenerate.status == "rank_deficient" and np.isnan(degenerate.f_max)


def side_pinch(y: float) -> GraspPose:
    """A horizontal pinch across a 4 cm wide block: normals along ±x, no vertical normal component."""
    contacts = np.array([[0.02, y, 0.0], [-0.02, y, 0.0]])
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    return GraspPose(np.eye(4), 0.04, contacts, normals)


def test_unbalanceable_load_is_reported_infeasible_not_as_a_number():
    # horizontal pinches on a frictionless object cannot carry its weight
    frictionless = evaluate_grasps([side_pinch(-0.5), side_pinch(0.5)], np.zeros(3), mass=1.0, friction=0.0)
    assert frictionless.status == "infeasible" and np.isnan(frictionless.f_max)
    # with friction the same grasps hold it: each of the four contacts carries a quarter of the weight
    rough = evaluate_grasps([side_pinch(-0.5), side_pinch(0.5)], np.zeros(3), mass=1.0, friction=0.5)
    assert rough.status == "optimal" and rough.f_max == pytest.approx(np.hypot(0.25, 0.5), rel=1e-3)


def test_repeated_solves_reuse_one_problem():
    from collabot.grasping.metrics import _force_problem

    _force_problem.cache_clear()
    for x in (0.4, 0.5, 0.6):
        evaluate_grasps([pinch(-x), pinch(x)], np.zeros(3), 1.0, 0.5)
    assert _force_problem.cache_info().misses == 1 and _force_problem.cache_info().hits == 2


contact_sets = st.lists(
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1),
              st.floats(-1, 1)).filter(lambda c: np.linalg.norm(c[3:]) > 0.1),
    min_size=2, max_size=6,
)


@settings(max_examples=40, deadline=None)
@given(contacts=contact_sets, seed=st.integers(0, 2**16))
def test_omega_and_msv_are_invariant_to_relabelling_and_rigid_motion(contacts, seed):
    data = np.array(contacts)
    points, normals = data[:, :3], data[:, 3:] / np.linalg.norm(data[:, 3:], axis=1, keepdims=True)
    com = np.array([0.1, -0.2, 0.3])
    G = grasp_matrix(points, normals, com)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(points))
    G_perm = grasp_matrix(points[order], normals[order], com)
    assert omega(G_perm) == pytest.approx(omega(G), abs=1e-9)
    assert min_singular_value(G_perm) == pytest.approx(min_singular_value(G), abs=1e-9)
    R = Rotation.random(random_state=seed).as_matrix()
    t = rng.normal(size=3)
    G_moved = grasp_matrix(points @ R.T + t, normals @ R.T, R @ com + t)
    assert omega(G_moved) == pytest.approx(omega(G), abs=1e-9)
    assert min_singular_value(G_moved) == pytest.approx(min_singular_value(G), abs=1e-9)


def test_contact_forces_are_thread_safe():
    """Task runners solve from several threads at once: each thread must get its own cvxpy problem."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(0)
    points = rng.normal(size=(4, 3))
    normals = -points / np.linalg.norm(points, axis=1, keepdims=True)
    G = grasp_matrix(points, normals, np.zeros(3))
    wrench = np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0])
    expected, _ = contact_forces(G, wrench, 0.8)
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: contact_forces(G, wrench, 0.8)[0], range(40)))
    for forces in results:
        np.testing.assert_allclose(forces, expected, atol=1e-4)  # interior-point tolerance


def test_carry_load_corners_hold_the_accelerations_beside_gravity():
    load = CarryLoad(acceleration_mps2=1.0, angular_acceleration_radps2=2.0, gyration_radius_m=0.5)
    down = np.array([0.0, 0.0, -1.0])
    corners = np.array(load.wrenches(4.0, down))
    assert len(corners) == 8 and len({tuple(c) for c in corners}) == 8
    np.testing.assert_allclose(corners[:, :3] @ down, 4.0 * 9.81)  # gravity in every corner
    horizontal = corners[:, :3] - np.outer(corners[:, :3] @ down, down)
    np.testing.assert_allclose(np.abs(horizontal[:, :2]), 4.0 * 1.0)  # ±m a along each horizontal axis
    np.testing.assert_allclose(np.abs(corners[:, 5]), 4.0 * 0.25 * 2.0)  # ±m r² α about the vertical
    assert CarryLoad.bounded(0.0, 0.0, 0.5) is None
    assert load.wrenches(4.0, down)[0].shape == (6,) and len(CarryLoad().wrenches(4.0, down)) == 1


def test_carry_aware_f_max_is_the_paper_f_max_at_rest_and_grows_with_the_carry():
    grasps = [side_pinch(-0.5), side_pinch(0.5)]
    still = evaluate_grasps(grasps, np.zeros(3), mass=1.0, friction=0.5)
    assert evaluate_grasps(grasps, np.zeros(3), mass=1.0, friction=0.5, carry=CarryLoad()).f_max == still.f_max
    figures = [evaluate_grasps(grasps, np.zeros(3), mass=1.0, friction=0.5,
                               carry=CarryLoad(a, 0.0, 0.5)).f_max for a in (0.025, 1.0, 3.0)]
    assert still.f_max <= figures[0] < figures[1] < figures[2]
    assert figures[0] < 1.01 * still.f_max  # the planner's carries: under a per cent
    turning = evaluate_grasps(grasps, np.zeros(3), mass=1.0, friction=0.5, carry=CarryLoad(0.0, 5.0, 0.5)).f_max
    assert turning > still.f_max
