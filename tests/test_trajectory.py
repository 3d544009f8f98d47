"""Phase timing: monotonic time, at rest at phase ends, speed limits respected."""

from __future__ import annotations

import numpy as np

from collabot.robots.trajectory import ARM_SPEED_LIMIT, BASE_SPEED_LIMITS, TrajectoryBuilder


def test_phases_start_and_end_at_rest_within_speed_limits():
    q0 = np.zeros((2, 9))
    builder = TrajectoryBuilder(q_start=q0, grip_start=np.zeros(2))
    goal = q0.copy()
    goal[0, 0] = 1.5
    goal[1, 5] = 1.0
    builder.add_path("move", np.linspace(q0, goal, 20)[1:])
    builder.add_hold("close", 1.0, grip=np.ones(2))
    trajectory = builder.build()
    assert np.all(np.diff(trajectory.times) > 0)
    velocity = np.diff(trajectory.q, axis=0) / np.diff(trajectory.times)[:, None, None]
    limits = np.r_[BASE_SPEED_LIMITS, np.full(6, ARM_SPEED_LIMIT)]
    assert np.all(np.abs(velocity) <= limits * 1.02)
    assert np.abs(velocity[0]).max() < 0.05 * limits.max() and np.abs(velocity[-1]).max() < 1e-9
    np.testing.assert_allclose(trajectory.q[-1], goal)
    start, end = trajectory.phase_span("close")
    assert end - start > 0.9
    np.testing.assert_allclose(trajectory.grip[-1], 1.0)
    assert trajectory.phase_names == ("move", "close")
