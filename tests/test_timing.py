"""Motion timing: TOPP-RA on the shared carry path within every limit, Ruckig segments within jerk limits."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from collabot.geometry import make_transform, rotation_about_z
from collabot.planning.timing import (
    JointLimits,
    TimedPath,
    TimedSamples,
    builder_phase,
    object_poses_at,
    ruckig_segment,
    time_shared_path,
)
from collabot.robots.trajectory import SAMPLE_RATE_HZ, TrajectoryBuilder

ROBOTS, JOINTS, WAYPOINTS = 2, 9, 20


@pytest.fixture(scope="module")
def limits() -> JointLimits:
    return JointLimits.for_robot(SimpleNamespace(num_joints=JOINTS))


@pytest.fixture(scope="module")
def path() -> np.ndarray:
    """(K, 2, 9) smooth, curved joint path: every joint moves, each differently."""
    s = np.linspace(0.0, 1.0, WAYPOINTS)[:, None, None]
    robot = np.arange(ROBOTS)[None, :, None]
    joint = np.arange(JOINTS)[None, None, :]
    return 0.4 * np.sin(2 * np.pi * s * (1 + 0.1 * joint) + robot) + 0.3 * s * (joint % 3 + robot)


@pytest.fixture(scope="module")
def timed(path, limits):
    return time_shared_path(path, [limits] * ROBOTS)


def _ratios(samples: TimedSamples, limits: JointLimits) -> tuple[np.ndarray, np.ndarray]:
    count = len(samples.times)
    velocity = np.abs(samples.qd.reshape(count, -1)) / limits.velocity
    acceleration = np.abs(samples.qdd.reshape(count, -1)) / limits.acceleration
    return velocity, acceleration


def test_for_robot_orders_base_then_arm(limits):
    np.testing.assert_allclose(limits.velocity, [0.5, 0.5, 1.0, *[1.0] * 6])
    np.testing.assert_allclose(limits.acceleration, [1.0, 1.0, 2.0, *[2.0] * 6])
    assert limits.jerk.shape == (JOINTS,)
    assert JointLimits.stack([limits] * 3).velocity.shape == (3 * JOINTS,)


def test_shared_path_within_every_limit(timed, limits):
    stacked = JointLimits.stack([limits] * ROBOTS)
    velocity, acceleration = _ratios(timed, stacked)
    assert velocity.max() <= 1 + 1e-6 and acceleration.max() <= 1 + 1e-6
    dt = np.diff(timed.times)
    np.testing.assert_allclose(dt, dt[0])
    assert dt[0] <= 1 / SAMPLE_RATE_HZ + 1e-12
    q = timed.q.reshape(len(timed.times), -1)
    finite_velocity = np.abs(np.diff(q, axis=0)) / dt[0]
    finite_acceleration = np.abs(np.diff(q, 2, axis=0)) / dt[0] ** 2
    assert np.all(finite_velocity <= stacked.velocity * (1 + 1e-6))
    assert np.all(finite_acceleration <= stacked.acceleration * 1.02)


def test_shared_path_is_time_optimal(timed, limits):
    velocity, acceleration = _ratios(timed, JointLimits.stack([limits] * ROBOTS))
    assert max(velocity.max(), acceleration.max()) > 0.98


def test_shared_path_rests_at_both_ends_and_passes_every_waypoint(timed, path):
    assert np.abs(timed.qd[[0, -1]]).max() < 1e-9
    np.testing.assert_allclose(timed.q[0], path[0], atol=1e-12)
    np.testing.assert_allclose(timed.q[-1], path[-1], atol=1e-9)
    times = timed.timing.waypoint_times()
    assert np.all(np.diff(times) > 0) and times[-1] == pytest.approx(timed.duration)
    q, _, _ = timed.at(times)
    np.testing.assert_allclose(q, path, atol=1e-9)


def test_object_follows_the_same_timing(timed):
    poses = np.array([make_transform(rotation_about_z(0.5 * k / WAYPOINTS), [0.1 * k, 0.0, 0.8])
                      for k in range(WAYPOINTS)])
    np.testing.assert_allclose(object_poses_at(poses, timed.timing, timed.timing.waypoint_times()), poses, atol=1e-9)
    assert object_poses_at(poses, timed.timing, timed.times).shape == (len(timed.times), 4, 4)


def test_min_duration_slows_uniformly(timed, path, limits):
    slow = time_shared_path(path, [limits] * ROBOTS, min_duration=2 * timed.duration)
    assert slow.duration == pytest.approx(2 * timed.duration)
    np.testing.assert_allclose(slow.timing.waypoint_times(), 2 * timed.timing.waypoint_times())
    assert np.abs(slow.qd).max() == pytest.approx(np.abs(timed.at(slow.times / 2)[1]).max() / 2)


def test_repeated_waypoints_are_timed_but_zero_length_is_an_error(timed: TimedPath, path: np.ndarray,
                                                                  limits: JointLimits) -> None:
    """A waypoint given twice is one waypoint: the same motion as without the copy, passed at one instant."""
    doubled = time_shared_path(np.repeat(path, 2, axis=0), [limits] * ROBOTS)
    assert doubled.duration == pytest.approx(timed.duration, rel=1e-6)
    times = doubled.timing.waypoint_times()
    np.testing.assert_allclose(times[0::2], times[1::2], atol=1e-9)  # each copy passed with its original
    np.testing.assert_allclose(times[0::2], timed.timing.waypoint_times(), rtol=1e-6, atol=1e-9)
    assert np.all(np.diff(times[0::2]) > 0)  # the distinct waypoints in order
    np.testing.assert_allclose(doubled.at(times)[0], np.repeat(path, 2, axis=0), atol=1e-9)
    np.testing.assert_allclose(doubled.q, timed.q, atol=1e-6)
    velocity, acceleration = _ratios(doubled, JointLimits.stack([limits] * ROBOTS))
    assert velocity.max() <= 1 + 1e-6 and acceleration.max() <= 1 + 1e-6
    assert np.abs(doubled.qd[[0, -1]]).max() < 1e-9
    with pytest.raises(ValueError, match="zero-length"):
        time_shared_path(np.repeat(path[:1], 5, axis=0), [limits] * ROBOTS)


def test_ruckig_segment_within_limits_and_exactly_at_target(limits):
    q0 = np.zeros(JOINTS)
    qd0 = np.r_[0.2, 0.0, 0.3, np.zeros(6)]
    qdd0 = np.r_[0.0, 0.5, 0.0, -1.0, np.zeros(5)]
    q1 = np.r_[1.0, -0.5, 0.8, np.linspace(-1.0, 1.0, 6)]
    dt = 0.01
    segment = ruckig_segment(q0, qd0, qdd0, q1, limits, dt)
    np.testing.assert_array_equal(segment.q[0], q0)
    np.testing.assert_allclose(segment.q[-1], q1, atol=1e-12)
    assert np.abs(segment.qd[-1]).max() < 1e-12 and np.abs(segment.qdd[-1]).max() < 1e-12
    velocity, acceleration = _ratios(segment, limits)
    assert velocity.max() <= 1 + 1e-9 and acceleration.max() <= 1 + 1e-9
    step = np.diff(segment.times)
    assert step.max() <= dt + 1e-12
    jerk = np.abs(np.diff(segment.qdd, axis=0)) / step[:, None]
    assert np.all(jerk <= limits.jerk * (1 + 1e-6))
    assert np.all(np.abs(segment.q[-2] - q1) > 0)  # synchronised: no DoF arrives early


def test_ruckig_segment_of_several_robots_keeps_their_shape(limits):
    q1 = np.array([np.full(JOINTS, 0.3), np.zeros(JOINTS)])
    zeros = np.zeros_like(q1)
    segment = ruckig_segment(zeros, zeros, zeros, q1, JointLimits.stack([limits] * 2), 0.04)
    assert segment.q.shape[1:] == (2, JOINTS)
    np.testing.assert_allclose(segment.q[-1], q1, atol=1e-12)


def test_builder_phase_appends_the_exact_samples(timed, path, limits):
    builder = TrajectoryBuilder(q_start=path[0].copy(), grip_start=np.ones(ROBOTS))
    q, duration = builder_phase(timed)
    builder._append("carry", q, builder.grip_last, duration)
    trajectory = builder.build()
    np.testing.assert_allclose(trajectory.times, timed.times, atol=1e-12)
    np.testing.assert_allclose(trajectory.q, timed.q)
    with pytest.raises(ValueError, match="positive duration"):
        builder_phase(ruckig_segment(path[0], np.zeros_like(path[0]), np.zeros_like(path[0]), path[0],
                                     JointLimits.stack([limits] * ROBOTS), 0.04))


def test_a_straight_ruckig_move_stays_on_its_joint_space_line(limits):
    q0 = np.zeros(9)
    q1 = np.array([0.4, -0.2, 0.3, 1.0, -0.5, 0.2, 0.0, 0.7, -0.3])
    moved = ruckig_segment(q0, np.zeros(9), np.zeros(9), q1, limits, 0.04, straight=True)
    s = moved.q @ q1 / (q1 @ q1)
    np.testing.assert_allclose(moved.q, s[:, None] * q1, atol=1e-9)  # every sample on the line q0 → q1
    assert np.all(np.diff(s) >= -1e-12) and np.isclose(s[-1], 1.0)
    assert np.all(np.abs(moved.qd) <= limits.velocity + 1e-9)
