"""Timed joint trajectories for all robots, built phase by phase.

Each phase is a sequence of joint waypoints for every robot, time-scaled with a minimum-jerk
profile over its normalised arc length so that each phase starts and ends at rest and no joint
exceeds its velocity limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Velocity limits of the planning joints: base x, y [m/s], base yaw [rad/s], each arm joint [rad/s].
BASE_SPEED_LIMITS = np.array([0.4, 0.4, 0.6])
ARM_SPEED_LIMIT = 0.8
SAMPLE_RATE_HZ = 25.0
MIN_JERK_PEAK = 1.875  # peak of ds/dτ for s(τ) = 10τ³ − 15τ⁴ + 6τ⁵


@dataclass(frozen=True)
class JointTrajectory:
    """Samples of every robot's planning joints and gripper command.

    Attributes:
        times: (T,) [s], starting at 0.
        q: (T, N, n) joint positions.
        grip: (T, N) gripper command, 0 open … 1 closed.
        phase: (T,) index into ``phase_names``.
        phase_names: names of the phases in order.
    """

    times: np.ndarray
    q: np.ndarray
    grip: np.ndarray
    phase: np.ndarray
    phase_names: tuple[str, ...]

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def phase_span(self, name: str) -> tuple[float, float]:
        """(start, end) time [s] of a phase."""
        k = self.phase_names.index(name)
        t = self.times[self.phase == k]
        return float(t[0]), float(t[-1])


@dataclass
class TrajectoryBuilder:
    """Appends phases; ``build`` returns the JointTrajectory."""

    q_start: np.ndarray  # (N, 10)
    grip_start: np.ndarray  # (N,)
    _times: list[float] = field(default_factory=list)
    _q: list[np.ndarray] = field(default_factory=list)
    _grip: list[np.ndarray] = field(default_factory=list)
    _phase: list[int] = field(default_factory=list)
    _names: list[str] = field(default_factory=list)

    @property
    def q_last(self) -> np.ndarray:
        return self._q[-1] if self._q else self.q_start

    def copy(self) -> TrajectoryBuilder:
        """A builder with the same phases so far that appends on its own (alternatives from one start)."""
        return TrajectoryBuilder(self.q_start.copy(), self.grip_start.copy(), list(self._times), list(self._q),
                                 list(self._grip), list(self._phase), list(self._names))

    @property
    def grip_last(self) -> np.ndarray:
        return self._grip[-1] if self._grip else self.grip_start

    def add_path(self, name: str, waypoints: np.ndarray, min_duration: float = 0.5) -> None:
        """Append a phase through (K, N, n) waypoints, starting from the current end state."""
        path = np.concatenate([self.q_last[None], waypoints], axis=0)
        limits = np.r_[BASE_SPEED_LIMITS, np.full(path.shape[-1] - 3, ARM_SPEED_LIMIT)]
        steps = np.abs(np.diff(path, axis=0)) / limits
        arc = np.concatenate([[0.0], np.cumsum(steps.max(axis=(1, 2)))])
        duration = max(MIN_JERK_PEAK * arc[-1], min_duration)
        count = max(int(np.ceil(duration * SAMPLE_RATE_HZ)), 2)
        tau = np.linspace(0.0, 1.0, count + 1)[1:]
        s = (10 * tau**3 - 15 * tau**4 + 6 * tau**5) * arc[-1]
        flat = path.reshape(len(path), -1)
        if arc[-1] > 0:
            samples = np.stack([np.interp(s, arc, flat[:, j]) for j in range(flat.shape[1])], axis=1)
        else:
            samples = np.repeat(flat[-1:], count, axis=0)
        self._append(name, samples.reshape(count, *self.q_start.shape), self.grip_last, duration)

    def add_timed(self, name: str, q: np.ndarray, duration: float) -> None:
        """Append (T, N, n) samples already timed evenly over ``duration`` [s] (TOPP-RA, Ruckig),
        the first following the current end state."""
        self._append(name, q, self.grip_last, duration)

    def add_hold(self, name: str, duration: float, grip: np.ndarray | None = None) -> None:
        """Hold the current joints for ``duration`` [s], ramping the gripper to ``grip``."""
        count = max(int(np.ceil(duration * SAMPLE_RATE_HZ)), 2)
        target = self.grip_last if grip is None else np.asarray(grip, dtype=float)
        ramp = np.linspace(0.0, 1.0, count)[:, None]
        grips = self.grip_last[None] + ramp * (target - self.grip_last)[None]
        q = np.repeat(self.q_last[None], count, axis=0)
        self._append(name, q, grips, duration)

    def _append(self, name: str, q: np.ndarray, grip: np.ndarray, duration: float) -> None:
        t0 = self._times[-1] if self._times else 0.0
        if not self._times:
            self._times.append(0.0)
            self._q.append(self.q_start.copy())
            self._grip.append(self.grip_start.copy())
            self._phase.append(0)
        k = len(self._names)
        self._names.append(name)
        times = t0 + np.linspace(0.0, duration, len(q) + 1)[1:]
        grip = np.broadcast_to(grip, (len(q), *self.grip_start.shape))
        for t, qi, gi in zip(times, q, grip, strict=True):
            self._times.append(float(t))
            self._q.append(qi)
            self._grip.append(np.array(gi))
            self._phase.append(k)

    def build(self) -> JointTrajectory:
        return JointTrajectory(
            times=np.array(self._times),
            q=np.array(self._q),
            grip=np.array(self._grip),
            phase=np.array(self._phase),
            phase_names=tuple(self._names),
        )
