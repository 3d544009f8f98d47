"""Time parameterisation of planned motion: TOPP-RA for the shared carry path, Ruckig for single moves.

While carrying, every robot must be at the same point of the object path at the same time, or the
grippers pull against each other. So the (K, N, n) joint paths of all robots are stacked into one
path of N·n coordinates over a single path parameter s, and TOPP-RA finds the fastest s(t) under
every robot's joint velocity and acceleration limits at once: the slowest robot at each s sets the
pace for all. Moves without a closed chain (stage 1 segments, starts and stops) are state-to-state,
so Ruckig gives them jerk-limited, time-synchronised profiles.

Both produce evenly spaced samples ending exactly at the phase end, which is the form
``TrajectoryBuilder`` stores (see ``builder_phase``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import ruckig
import toppra
import toppra.algorithm
import toppra.constraint
from scipy.spatial.transform import Rotation, Slerp

from collabot.robots.kinematics import RobotKinematics
from collabot.robots.trajectory import SAMPLE_RATE_HZ

# Conservative carry limits, well inside the UR5e datasheet (every joint ±180°/s): arm joints
# [rad/s, rad/s², rad/s³]; holonomic base x, y [m/s, m/s², m/s³] and yaw [rad/s, rad/s², rad/s³].
# Jerk is our choice: full acceleration is reached in 0.2 s.
ARM_LIMITS = (1.0, 2.0, 10.0)
BASE_LINEAR_LIMITS = (0.5, 1.0, 5.0)
BASE_YAW_LIMITS = (1.0, 2.0, 10.0)
# TOPP-RA checks the limits only at grid points: each waypoint interval is split into at least
# this many grid intervals, and into more where it is long (``GRID_DENSITY`` per unit of s).
GRID_PER_INTERVAL = 4
GRID_DENSITY = 400
CHECKS_PER_GRID_INTERVAL = 4  # points between grid points where the limits are re-checked


@dataclass(frozen=True)
class JointLimits:
    """Symmetric per-joint limits (n,) of one robot, or of several stacked robots.

    Attributes:
        velocity: [m/s or rad/s].
        acceleration: [m/s² or rad/s²].
        jerk: [m/s³ or rad/s³]; only Ruckig uses it (TOPP-RA's profiles are not jerk-limited).
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def for_robot(cls, kin: RobotKinematics, acceleration_scale: float = 1.0) -> JointLimits:
        """Carry limits of one robot's planning joints: base x, y, yaw, then every arm joint.

        ``acceleration_scale`` scales the acceleration (and jerk) limits: while a grasped object is
        carried, friction in the grippers, not the motors, bounds how hard the robots may accelerate.
        """
        rows = [BASE_LINEAR_LIMITS, BASE_LINEAR_LIMITS, BASE_YAW_LIMITS] + [ARM_LIMITS] * (kin.num_joints - 3)
        velocity, acceleration, jerk = np.array(rows, dtype=float).T
        return cls(velocity, acceleration_scale * acceleration, acceleration_scale * jerk)

    @classmethod
    def stack(cls, limits: Sequence[JointLimits]) -> JointLimits:
        """Limits of several robots as one, in robot order (matches ``q.reshape(-1)`` of (N, n) joints)."""
        return cls(*(np.concatenate([getattr(lim, name) for lim in limits])
                     for name in ("velocity", "acceleration", "jerk")))


@dataclass(frozen=True)
class TimedSamples:
    """Evenly spaced samples of a timed motion, from rest or a given state to its end.

    Attributes:
        times: (T,) [s], from 0 to the duration.
        q, qd, qdd: (T, ...) positions, velocities and accelerations, each sample shaped like the input.
    """

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1])


@dataclass(frozen=True)
class PathTiming:
    """The shared path parameter s(t) ∈ [0, 1]: constant ds²/dt² acceleration between grid points.

    Anything else defined along the same waypoints (the object's poses) is timed identically by
    evaluating it at ``at(t)[0]``, with waypoint k at s = ``knots[k]``.

    Attributes:
        knots: (K,) s of each waypoint (normalised, limit-weighted joint arc length).
        grid_s, grid_t, grid_sd: (G,) grid points, the time each is reached and ds/dt there.
    """

    knots: np.ndarray
    grid_s: np.ndarray
    grid_t: np.ndarray
    grid_sd: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.grid_t[-1])

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, ds/dt, d²s/dt²) at ``times`` [s] (clamped to the duration)."""
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        i = np.clip(np.searchsorted(self.grid_t, t, side="right") - 1, 0, len(self.grid_t) - 2)
        u = self._segment_accelerations()[i]
        dt = t - self.grid_t[i]
        sd = self.grid_sd[i] + u * dt
        return self.grid_s[i] + dt * (self.grid_sd[i] + 0.5 * u * dt), sd, u

    def time_at(self, s: np.ndarray) -> np.ndarray:
        """Inverse of s(t): when each path parameter in ``s`` is reached [s]."""
        s = np.asarray(s, dtype=float)
        i = np.clip(np.searchsorted(self.grid_s, s, side="right") - 1, 0, len(self.grid_s) - 2)
        u = self._segment_accelerations()[i]
        ds = s - self.grid_s[i]
        v0 = self.grid_sd[i]
        # root of s_i + v0 dt + u dt²/2 = s, in the form that stays finite for u → 0 (and is 0 at rest)
        root = v0 + np.sqrt(np.maximum(v0**2 + 2 * u * ds, 0.0))
        return self.grid_t[i] + 2 * ds / np.maximum(root, np.finfo(float).tiny)

    def waypoint_times(self) -> np.ndarray:
        """(K,) time [s] each waypoint is passed."""
        return self.time_at(self.knots)

    def scaled(self, factor: float) -> PathTiming:
        """The same s-profile slowed uniformly by ``factor`` ≥ 1: velocities / factor, accelerations / factor²."""
        return PathTiming(self.knots, self.grid_s, self.grid_t * factor, self.grid_sd / factor)

    def _segment_accelerations(self) -> np.ndarray:
        return np.diff(self.grid_sd**2) / (2 * np.diff(self.grid_s))


@dataclass(frozen=True)
class TimedPath(TimedSamples):
    """A TOPP-RA-timed shared path: samples at the control rate, the s(t) profile and the spline in s."""

    timing: PathTiming = field(kw_only=True)
    spline: toppra.SplineInterpolator = field(kw_only=True, repr=False)

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) at any ``times`` [s], each (len(times), N, n)."""
        q, qd, qdd = _evaluate(self.spline, *self.timing.at(times))
        shape = (len(q), *self.q.shape[1:])
        return q.reshape(shape), qd.reshape(shape), qdd.reshape(shape)


def time_shared_path(
    path: np.ndarray, limits: Sequence[JointLimits], control_rate_hz: float = SAMPLE_RATE_HZ,
    min_duration: float = 0.0,
) -> TimedPath:
    """Fastest rest-to-rest timing of a (K, N, n) joint path of all robots along one shared s.

    The waypoints are splined over their normalised, limit-weighted arc length (consecutive
    duplicates share a knot). TOPP-RA enforces the limits at grid points only, so the profile is
    re-checked between them and, where a limit is exceeded, slowed uniformly until it holds;
    ``min_duration`` [s] (e.g. from the object's own speed limits) slows it the same way.

    Raises:
        ValueError: if every waypoint is the same (nothing to time: hold instead) or TOPP-RA fails.
    """
    stacked = JointLimits.stack(limits)
    flat = np.asarray(path, dtype=float).reshape(len(path), -1)
    steps = np.linalg.norm(np.diff(flat, axis=0) / stacked.velocity, axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    if arc[-1] <= 1e-9:
        raise ValueError("zero-length path: all waypoints coincide")
    knots = arc / arc[-1]
    unique = np.concatenate([[True], np.diff(knots) > 1e-12])
    spline = toppra.SplineInterpolator(knots[unique], flat[unique])
    grid = _grid(knots[unique])
    constraints = [
        toppra.constraint.JointVelocityConstraint(stacked.velocity),
        toppra.constraint.JointAccelerationConstraint(np.column_stack([-stacked.acceleration, stacked.acceleration])),
    ]
    solver = toppra.algorithm.TOPPRA(constraints, spline, gridpoints=grid, solver_wrapper="seidel")
    solver.compute_parameterization(0.0, 0.0)
    if solver.problem_data.return_code != toppra.algorithm.ParameterizationReturnCode.Ok:
        raise ValueError(f"TOPP-RA failed: {solver.problem_data.return_code}")
    sd = np.asarray(solver.problem_data.sd_vec, dtype=float)
    sd[[0, -1]] = 0.0
    grid_t = np.concatenate([[0.0], np.cumsum(2 * np.diff(grid) / (sd[:-1] + sd[1:]))])
    timing = PathTiming(knots, grid, grid_t, sd)
    timing = timing.scaled(max(_limit_excess(timing, spline, stacked), min_duration / timing.duration, 1.0))
    count = max(int(np.ceil(timing.duration * control_rate_hz)), 1)
    times = np.linspace(0.0, timing.duration, count + 1)
    q, qd, qdd = (x.reshape(len(times), *path.shape[1:]) for x in _evaluate(spline, *timing.at(times)))
    return TimedPath(times, q, qd, qdd, timing=timing, spline=spline)


def object_poses_at(poses: np.ndarray, timing: PathTiming, times: np.ndarray) -> np.ndarray:
    """(T, 4, 4) object poses at ``times`` for (K, 4, 4) ``poses`` at the path's waypoints.

    Position is linear and rotation spherical-linear in s between waypoints, so the object passes
    each waypoint exactly when the joints do.
    """
    s = timing.at(times)[0]
    knots, index = np.unique(timing.knots, return_index=True)
    out = np.tile(np.eye(4), (len(s), 1, 1))
    out[:, :3, :3] = Slerp(knots, Rotation.from_matrix(poses[index, :3, :3]))(s).as_matrix()
    for axis in range(3):
        out[:, axis, 3] = np.interp(s, knots, poses[index, axis, 3])
    return out


def ruckig_segment(
    q0: np.ndarray, qd0: np.ndarray, qdd0: np.ndarray, q1: np.ndarray, limits: JointLimits, dt: float,
    straight: bool = False,
) -> TimedSamples:
    """Time-optimal jerk-limited move from (q0, qd0, qdd0) to rest at ``q1``, every DoF arriving together.

    Joints of any shape (n,) or (N, n) go in; ``limits`` is stacked to match ``q0.reshape(-1)``.
    Samples are evenly spaced at the largest step ≤ ``dt`` that ends exactly at the target. With
    ``straight`` (from rest) every DoF runs the same normalised profile (Ruckig's phase
    synchronisation), so the move stays on the joint-space line a collision check was run on.

    Raises:
        ValueError: if Ruckig rejects the input (e.g. a start state that cannot be braked in limits).
    """
    shape = np.shape(q0)
    dofs = int(np.prod(shape))
    inp = ruckig.InputParameter(dofs)
    inp.current_position = np.ravel(q0).tolist()
    inp.current_velocity = np.ravel(qd0).tolist()
    inp.current_acceleration = np.ravel(qdd0).tolist()
    inp.target_position = np.ravel(q1).tolist()
    inp.target_velocity = [0.0] * dofs
    inp.target_acceleration = [0.0] * dofs
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()
    if straight:
        inp.synchronization = ruckig.Synchronization.Phase
    trajectory = ruckig.Trajectory(dofs)
    result = ruckig.Ruckig(dofs).calculate(inp, trajectory)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise ValueError(f"Ruckig failed: {result}")
    count = max(int(np.ceil(trajectory.duration / dt - 1e-9)), 1)
    times = np.linspace(0.0, trajectory.duration, count + 1)
    states = np.array([trajectory.at_time(t)[:3] for t in times])  # (T, 3, dofs)
    q, qd, qdd = (states[:, k].reshape(len(times), *shape) for k in range(3))
    return TimedSamples(times, q, qd, qdd)


def builder_phase(samples: TimedSamples) -> tuple[np.ndarray, float]:
    """(q[1:], duration): what ``TrajectoryBuilder._append`` takes for a phase of these samples.

    The builder places a phase's samples evenly after its current end, which is ``samples.q[0]``;
    so the first sample is dropped and the rest keep their exact times.

    Raises:
        ValueError: for a motion of zero duration (a single sample): there is no phase to add.
    """
    if len(samples.times) < 2 or samples.duration <= 0.0:
        raise ValueError("a phase needs a positive duration")
    return samples.q[1:], samples.duration


def _grid(knots: np.ndarray) -> np.ndarray:
    """Grid points in s containing every knot, each interval split into enough pieces."""
    pieces = [np.linspace(a, b, max(GRID_PER_INTERVAL, int(np.ceil((b - a) * GRID_DENSITY))) + 1)[:-1]
              for a, b in itertools.pairwise(knots)]
    return np.concatenate([*pieces, knots[-1:]])


def _limit_excess(timing: PathTiming, spline: toppra.SplineInterpolator, limits: JointLimits) -> float:
    """Uniform slow-down factor (≥ 1 when needed) that brings every re-checked point within the limits."""
    fractions = np.linspace(0.0, 1.0, CHECKS_PER_GRID_INTERVAL + 1)
    t = (timing.grid_t[:-1, None] + fractions * np.diff(timing.grid_t)[:, None]).ravel()
    _, qd, qdd = _evaluate(spline, *timing.at(t))
    velocity = np.max(np.abs(qd) / limits.velocity)
    acceleration = np.max(np.abs(qdd) / limits.acceleration)
    return float(max(velocity, np.sqrt(acceleration)))


def _evaluate(
    spline: toppra.SplineInterpolator, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat (q, qd, qdd) by the chain rule: qd = q' ṡ, qdd = q'' ṡ² + q' s̈."""
    dq = spline(s, 1)
    return spline(s), dq * sd[:, None], spline(s, 2) * sd[:, None] ** 2 + dq * sdd[:, None]
