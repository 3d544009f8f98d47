"""Closed-chain reactive control after NEO: one QP per control step for all N robots together.

Each step solves, over the joint velocities q̇ (N·n) and the task slacks δ (N·6),

    min  ½ q̇ᵀ W q̇ + λ_δ ‖δ‖² − g_mᵀ q̇
    s.t. J_i q̇_i + δ_i = v_i*                          every gripper moves with the object
         q̇_lo ≤ q̇ ≤ q̇_hi                             speed limits and joint-limit dampers
         n̂ᵀ J_p q̇ ≤ ξ (d − d_s) / (d_i − d_s)          per robot-point / obstacle pair

v_i* is the object twist carried to grip site i (as if rigidly attached) plus a proportional
pull back onto T_w_o @ T_o_site_i, so the grippers keep their relative poses: that is the closed
chain. W makes the base cheaper than the arm, so the base does the travelling; g_m is the
gradient of the arm's manipulability, which keeps the arm away from singular postures. The slack
lets the QP stay feasible when a damper blocks the commanded twist: a large slack marks an
object pose the robots cannot follow (for the replanner), instead of a failed solve.

n̂ is the unit vector from the robot point towards the obstacle, so n̂ᵀ J_p q̇ is the speed of
approach; the damper lets the gap close at most exponentially and stops it at d_s.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from typing import Literal

import clarabel
import cvxpy as cp
import mujoco
import numpy as np
import scipy.sparse as sparse
from scipy.spatial.transform import Rotation

from collabot.planning.carry import closed_chain_error
from collabot.planning.context import PlanningContext
from collabot.planning.distances import ClosestPoint, closest_obstacles, place_robots
from collabot.planning.grasp_ik import GraspConfiguration
from collabot.planning.ik import pose_error

Backend = Literal["clarabel", "cvxpy"]


@dataclass(frozen=True)
class NeoOptions:
    """Weights, limits and damper settings of the controller (units: m, rad, s).

    Attributes:
        base_weight / arm_weight: diagonal of W for base joints (x, y, yaw) and arm joints.
        slack_weight: λ_δ; large, so a twist is given up only when a constraint forces it.
        manipulability_gain: scale of the manipulability gradient rewarded in the cost.
        max_base_speed / max_arm_speed: |q̇| bounds [m/s or rad/s].
        joint_influence / joint_stop / joint_gain: ρ_i, ρ_s, ξ_q of the joint-limit dampers.
        obstacle_influence / obstacle_stop / obstacle_gain: d_i, d_s, ξ of the collision dampers.
        pairs_per_robot: most collision dampers per robot per step (the nearest ones).
        pose_gain: proportional gain [1/s] pulling each grip site onto its target.
        slack_tolerance: ‖δ_i‖ above which a step counts as not followed.
        avoid_obstacles: whether collision dampers are added at all.
    """

    base_weight: float = 0.1
    arm_weight: float = 1.0
    slack_weight: float = 1e5
    manipulability_gain: float = 0.01
    max_base_speed: float = 0.5
    max_arm_speed: float = 1.0
    joint_influence: float = 0.2
    joint_stop: float = 0.02
    joint_gain: float = 1.0
    obstacle_influence: float = 0.3
    obstacle_stop: float = 0.05
    obstacle_gain: float = 1.0
    pairs_per_robot: int = 8
    pose_gain: float = 5.0
    slack_tolerance: float = 1e-3
    avoid_obstacles: bool = True

    def weights(self, num_joints: int) -> np.ndarray:
        """(n,) diagonal of one robot's block of W."""
        return np.r_[np.full(3, self.base_weight), np.full(num_joints - 3, self.arm_weight)]

    def speed_limits(self, num_joints: int) -> np.ndarray:
        """(n,) symmetric joint speed bounds of one robot."""
        return np.r_[np.full(3, self.max_base_speed), np.full(num_joints - 3, self.max_arm_speed)]


@dataclass(frozen=True)
class QPStep:
    """Numbers of one control step (N robots, n joints each, M collision rows).

    Attributes:
        jacobians: (N, 6, n) grip-site Jacobians.
        twists: (N, 6) commanded grip-site twists v_i* (linear, angular; world frame).
        lower / upper: (N·n,) joint-velocity bounds, dampers included.
        reward: (N·n,) linear reward g_m on q̇ (the manipulability gradient).
        rows / limits: (M, N·n) and (M,) collision dampers ``rows @ q̇ ≤ limits``.
    """

    jacobians: np.ndarray
    twists: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    reward: np.ndarray
    rows: np.ndarray
    limits: np.ndarray


@dataclass(frozen=True)
class QPSolution:
    """``qdot`` (N, n), ``slack`` (N, 6), whether the solver succeeded, its wall time [s]."""

    qdot: np.ndarray
    slack: np.ndarray
    solved: bool
    solve_s: float


class ClosedChainQP:
    """The per-step QP for a fixed robot count, built once and re-solved with new numbers.

    ``backend="cvxpy"`` keeps a DPP-parametrised cvxpy problem (canonicalised once, its
    Parameters refreshed per step); ``"clarabel"`` writes the conic form itself and calls
    Clarabel directly, skipping cvxpy's per-solve bookkeeping (the faster of the two, see
    benchmarks/neo_qp.py).

    Args:
        weights: (n,) diagonal of one robot's block of W.
        max_rows: collision rows the cvxpy problem reserves (unused rows are padded away).
    """

    def __init__(self, num_robots: int, num_joints: int, weights: np.ndarray, slack_weight: float,
                 max_rows: int, backend: Backend = "clarabel") -> None:
        self.num_robots, self.num_joints, self.max_rows = num_robots, num_joints, max_rows
        self.backend = backend
        nq, ns = num_robots * num_joints, num_robots * 6
        self._nq, self._ns = nq, ns
        w = np.tile(weights, num_robots)
        if backend == "clarabel":
            self._P = sparse.triu(sparse.diags(np.r_[w, np.full(ns, 2.0 * slack_weight)]), format="csc")
            self._settings = clarabel.DefaultSettings()
            self._settings.verbose = False
        else:
            self._build_cvxpy(w, slack_weight)

    def _build_cvxpy(self, w: np.ndarray, slack_weight: float) -> None:
        N, n, nq = self.num_robots, self.num_joints, self._nq
        self._qd, self._delta = cp.Variable(nq), cp.Variable(self._ns)
        self._J = [cp.Parameter((6, n)) for _ in range(N)]
        self._v = cp.Parameter(self._ns)
        self._lo, self._hi, self._g = cp.Parameter(nq), cp.Parameter(nq), cp.Parameter(nq)
        self._A, self._b = cp.Parameter((self.max_rows, nq)), cp.Parameter(self.max_rows)
        qd, delta = self._qd, self._delta
        cost = (0.5 * cp.sum_squares(cp.multiply(np.sqrt(w), qd)) + slack_weight * cp.sum_squares(delta)
                - self._g @ qd)
        constraints = [self._J[i] @ qd[i * n:(i + 1) * n] + delta[6 * i:6 * i + 6] == self._v[6 * i:6 * i + 6]
                       for i in range(N)]
        constraints += [qd >= self._lo, qd <= self._hi, self._A @ qd <= self._b]
        self._problem = cp.Problem(cp.Minimize(cost), constraints)
        assert self._problem.is_dpp()

    def solve(self, step: QPStep) -> QPSolution:
        """Joint velocities and slacks for ``step``; on a solver failure q̇ = 0 and ``solved`` False."""
        started = time.perf_counter()
        x = self._solve_clarabel(step) if self.backend == "clarabel" else self._solve_cvxpy(step)
        solve_s = time.perf_counter() - started
        if x is None:
            zeros = np.zeros((self.num_robots, self.num_joints))
            return QPSolution(zeros, np.zeros((self.num_robots, 6)), False, solve_s)
        qdot = x[:self._nq].reshape(self.num_robots, self.num_joints)
        return QPSolution(qdot, x[self._nq:].reshape(self.num_robots, 6), True, solve_s)

    def _solve_clarabel(self, step: QPStep) -> np.ndarray | None:
        # the matrix is small (≈ 100 × 45 for N = 3): filling it densely and converting once is far
        # cheaper than stacking scipy blocks
        n, nq, ns = self.num_joints, self._nq, self._ns
        A = np.zeros((ns + 2 * nq + len(step.limits), nq + ns))
        for i, J in enumerate(step.jacobians):
            A[6 * i:6 * i + 6, i * n:(i + 1) * n] = J
        A[:ns, nq:] = np.eye(ns)
        A[ns:ns + nq, :nq] = np.eye(nq)
        A[ns + nq:ns + 2 * nq, :nq] = -np.eye(nq)
        A[ns + 2 * nq:, :nq] = step.rows
        A = sparse.csc_matrix(A)
        b = np.r_[step.twists.ravel(), step.upper, -step.lower, step.limits]
        cones = [clarabel.ZeroConeT(ns), clarabel.NonnegativeConeT(2 * nq + len(step.limits))]
        solver = clarabel.DefaultSolver(self._P, np.r_[-step.reward, np.zeros(ns)], A, b, cones, self._settings)
        solution = solver.solve()
        if str(solution.status) not in ("Solved", "AlmostSolved"):
            return None
        return np.asarray(solution.x)

    def _solve_cvxpy(self, step: QPStep) -> np.ndarray | None:
        M = len(step.limits)
        if self.max_rows < M:
            raise ValueError(f"{M} collision rows, the problem was built for {self.max_rows}")
        for J_param, J in zip(self._J, step.jacobians, strict=True):
            J_param.value = J
        self._v.value = step.twists.ravel()
        self._lo.value, self._hi.value, self._g.value = step.lower, step.upper, step.reward
        rows = np.zeros((self.max_rows, self._nq))
        rows[:M] = step.rows
        limits = np.ones(self.max_rows)  # a zero row with limit 1 never binds
        limits[:M] = step.limits
        self._A.value, self._b.value = rows, limits
        self._problem.solve(solver=cp.CLARABEL)
        if self._problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return None
        return np.r_[self._qd.value, self._delta.value]


def manipulability_gradient(J_v: np.ndarray, J_w: np.ndarray) -> tuple[float, np.ndarray]:
    """Yoshikawa manipulability m = √det(J_v J_vᵀ) of an arm and its gradient over the arm joints.

    The arm joints must be hinges of one serial chain, in chain order (J_w's columns are their
    axes). Differentiating J_v,k = z_k × (p_e − p_k): a joint j at or before k turns everything
    after it, so ∂J_v,k/∂q_j = z_j × J_v,k; a joint after k only moves the end point, so
    ∂J_v,k/∂q_j = z_k × J_v,j. Then ∂m/∂q_j = m · tr((J_v J_vᵀ)⁻¹ J_v H_jᵀ) with H_j = ∂J_v/∂q_j.

    Args:
        J_v / J_w: (3, k) linear and angular Jacobian columns of the arm joints.
    """
    A = J_v @ J_v.T
    det = float(np.linalg.det(A))
    if det <= 1e-18:
        return 0.0, np.zeros(J_v.shape[1])
    m = np.sqrt(det)
    cross = np.cross(J_w.T[:, None, :], J_v.T[None, :, :])  # [j, k] = z_j × J_v,k
    k = J_v.shape[1]
    H = np.where(np.triu(np.ones((k, k), dtype=bool))[:, :, None], cross, cross.transpose(1, 0, 2))
    B = np.linalg.solve(A, J_v)
    return float(m), m * np.einsum("ak,jka->j", B, H)


def object_twist(T_a: np.ndarray, T_b: np.ndarray, dt: float) -> np.ndarray:
    """(6,) constant twist (linear velocity of the origin, angular velocity; world) taking T_a to T_b in dt."""
    omega = Rotation.from_matrix(T_b[:3, :3] @ T_a[:3, :3].T).as_rotvec() / dt
    return np.r_[(T_b[:3, 3] - T_a[:3, 3]) / dt, omega]


def site_twist(twist_o: np.ndarray, p_o: np.ndarray, p_site: np.ndarray) -> np.ndarray:
    """(6,) twist of a point rigidly attached to the object (the adjoint in world coordinates)."""
    omega = twist_o[3:]
    return np.r_[twist_o[:3] + np.cross(omega, p_site - p_o), omega]


def joint_velocity_bounds(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, speed: np.ndarray,
                          options: NeoOptions) -> tuple[np.ndarray, np.ndarray]:
    """(n,) q̇ bounds: the speed limit, tightened within ρ_i of a joint limit so the joint stops at ρ_s.

    Inside ρ_s the damper turns negative and pushes the joint back out.
    """
    span = options.joint_influence - options.joint_stop
    hi, lo = speed.copy(), -speed
    with np.errstate(invalid="ignore"):  # unlimited joints: inf − inf never reaches the comparison
        to_upper, to_lower = upper - q, q - lower
        near_upper = np.isfinite(upper) & (to_upper < options.joint_influence)
        near_lower = np.isfinite(lower) & (to_lower < options.joint_influence)
    hi[near_upper] = np.minimum(hi, options.joint_gain * (to_upper - options.joint_stop) / span)[near_upper]
    lo[near_lower] = np.maximum(lo, -options.joint_gain * (to_lower - options.joint_stop) / span)[near_lower]
    return lo, np.maximum(hi, lo)


def collision_rows(ctx: PlanningContext, pairs: list[ClosestPoint], robots: list[int],
                   options: NeoOptions) -> tuple[np.ndarray, np.ndarray]:
    """(M, N·n) rows and (M,) limits of the collision dampers n̂ᵀ J_p q̇ ≤ ξ (d − d_s)/(d_i − d_s).

    n̂ points from the robot point towards the obstacle point; while penetrating (d < 0) the pair
    runs the other way, so the sign of d flips it back. Kinematics must be current in ctx.data.
    """
    n = ctx.robots[0].num_joints
    block = {r: i for i, r in enumerate(robots)}
    taken = dict.fromkeys(robots, 0)
    rows, limits = [], []
    jacp = np.zeros((3, ctx.model.nv))
    for pair in pairs:  # nearest first
        if pair.robot not in block or taken[pair.robot] >= options.pairs_per_robot:
            continue
        gap = pair.obstacle_point - pair.robot_point
        norm = float(np.linalg.norm(gap))
        if norm < 1e-9:
            continue
        normal = np.sign(pair.distance) * gap / norm if pair.distance != 0 else gap / norm
        mujoco.mj_jac(ctx.model, ctx.data, jacp, None, pair.robot_point, pair.body)
        row = np.zeros(len(robots) * n)
        i = block[pair.robot]
        row[i * n:(i + 1) * n] = normal @ jacp[:, ctx.robots[pair.robot].dof_addr]
        rows.append(row)
        limits.append(options.obstacle_gain * (pair.distance - options.obstacle_stop)
                      / (options.obstacle_influence - options.obstacle_stop))
        taken[pair.robot] += 1
    return np.reshape(rows, (len(rows), len(robots) * n)), np.asarray(limits, dtype=float)


@dataclass(frozen=True)
class StepState:
    """The assembled QP of one step plus what the tracker records about the state it came from."""

    qp: QPStep
    position_error: float  # largest grip-site distance from its target [m]
    rotation_error: float  # largest grip-site angle from its target [rad]
    min_distance: float  # nearest robot–obstacle distance [m] (inf if none within d_i)


def assemble_step(ctx: PlanningContext, configs: list[GraspConfiguration], q: np.ndarray, T_ref: np.ndarray,
                  T_next: np.ndarray, dt: float, options: NeoOptions) -> StepState:
    """The QP that moves (N, n) ``q`` with the object from ``T_ref`` to ``T_next`` within ``dt``."""
    if options.avoid_obstacles:
        pairs = closest_obstacles(ctx, q, options.obstacle_influence)
    else:
        place_robots(ctx, q)
        pairs = []
    twist_o = object_twist(T_ref, T_next, dt)
    jacobians, twists, lowers, uppers, rewards = [], [], [], [], []
    worst_p = worst_r = 0.0
    for c in configs:
        kin = ctx.robots[c.robot]
        J = kin.jacobian(ctx.data)
        target = T_ref @ c.T_o_site
        error = pose_error(target, kin.site_pose(ctx.data))
        worst_p = max(worst_p, float(np.linalg.norm(error[:3])))
        worst_r = max(worst_r, float(np.linalg.norm(error[3:])))
        jacobians.append(J)
        twists.append(site_twist(twist_o, T_ref[:3, 3], target[:3, 3]) + options.pose_gain * error)
        lo, hi = joint_velocity_bounds(q[c.robot], kin.lower, kin.upper, options.speed_limits(kin.num_joints), options)
        lowers.append(lo)
        uppers.append(hi)
        reward = np.zeros(kin.num_joints)
        if options.manipulability_gain > 0:
            reward[3:] = options.manipulability_gain * manipulability_gradient(J[:3, 3:], J[3:, 3:])[1]
        rewards.append(reward)
    rows, limits = collision_rows(ctx, pairs, [c.robot for c in configs], options)
    step = QPStep(np.array(jacobians), np.array(twists), np.concatenate(lowers), np.concatenate(uppers),
                  np.concatenate(rewards), rows, limits)
    return StepState(step, worst_p, worst_r, pairs[0].distance if pairs else np.inf)


@dataclass(frozen=True)
class TrackInfo:
    """What one tracking run measured, per control step k (object pose k → k + 1) and overall.

    Attributes:
        slack: (K−1, N) ‖δ_i‖ per step and robot.
        blocked: indices k + 1 of object poses some robot could not follow (slack over tolerance or
            a failed solve): collision-prone poses for the replanner.
        solve_s / step_s: (K−1,) QP solve time and whole control-step time [s].
        min_distance: (K−1,) nearest robot–obstacle distance [m] (inf beyond d_i).
        position_error / rotation_error: (K,) largest grip-site tracking error per pose [m, rad].
        closed_chain_position / closed_chain_rotation: carry.closed_chain_error of the path [m, rad].
    """

    slack: np.ndarray
    blocked: tuple[int, ...]
    solve_s: np.ndarray
    step_s: np.ndarray
    min_distance: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    closed_chain_position: float
    closed_chain_rotation: float

    def reached(self, position_tolerance: float, rotation_tolerance: float) -> bool:
        """Whether every grip site ended on its target at the path's last object pose."""
        return bool(self.position_error[-1] <= position_tolerance and self.rotation_error[-1] <= rotation_tolerance)


def track_object_path(ctx: PlanningContext, configs: list[GraspConfiguration], q_start: np.ndarray,
                      object_poses: np.ndarray, dt: float, options: NeoOptions | None = None,
                      qp: ClosedChainQP | None = None) -> tuple[np.ndarray, TrackInfo]:
    """Integrate q ← q + q̇ dt while the object reference steps through (K, 4, 4) ``object_poses``.

    ``q_start`` (N, n) holds the grasps with the object at ``object_poses[0]``; robots without a
    configuration stay put. Pass ``qp`` to reuse one built problem across calls.

    Returns:
        (K, N, n) joints (``[0]`` is ``q_start``, ``[k]`` belongs to object pose k) and the run's TrackInfo.
    """
    options = options or NeoOptions()
    n = ctx.robots[0].num_joints
    if qp is None:
        qp = ClosedChainQP(len(configs), n, options.weights(n), options.slack_weight,
                           options.pairs_per_robot * len(configs))
    robots = [c.robot for c in configs]
    K = len(object_poses)
    path = np.zeros((K, *q_start.shape))
    path[0] = q = q_start.copy()
    slack, solve_s, step_s, min_distance = np.zeros((K - 1, len(configs))), np.zeros(K - 1), np.zeros(K - 1), \
        np.zeros(K - 1)
    position_error, rotation_error, blocked = np.zeros(K), np.zeros(K), []
    for k in range(K - 1):
        started = time.perf_counter()
        state = assemble_step(ctx, configs, q, object_poses[k], object_poses[k + 1], dt, options)
        solution = qp.solve(state.qp)
        q[robots] += solution.qdot * dt
        step_s[k] = time.perf_counter() - started
        path[k + 1] = q
        slack[k] = np.linalg.norm(solution.slack, axis=1)
        solve_s[k], min_distance[k] = solution.solve_s, state.min_distance
        position_error[k], rotation_error[k] = state.position_error, state.rotation_error
        if not solution.solved or slack[k].max() > options.slack_tolerance:
            blocked.append(k + 1)
    position_error[-1], rotation_error[-1] = _site_errors(ctx, configs, q, object_poses[-1])
    chain_p, chain_r = closed_chain_error(ctx, path[:, robots])
    return path, TrackInfo(slack, tuple(blocked), solve_s, step_s, min_distance, position_error, rotation_error,
                           chain_p, chain_r)


def _site_errors(ctx: PlanningContext, configs: list[GraspConfiguration], q: np.ndarray,
                 T_w_o: np.ndarray) -> tuple[float, float]:
    """Largest grip-site position [m] and rotation [rad] error against ``T_w_o @ T_o_site``."""
    place_robots(ctx, q)
    errors = np.array([pose_error(T_w_o @ c.T_o_site, ctx.robots[c.robot].site_pose(ctx.data)) for c in configs])
    return float(np.linalg.norm(errors[:, :3], axis=1).max()), float(np.linalg.norm(errors[:, 3:], axis=1).max())


def timed_object_poses(waypoints: np.ndarray, dt: float, speed: float, yaw_rate: float) -> np.ndarray:
    """(K, 4, 4) object references one control step apart along (W, 4, 4) ``waypoints``.

    Each segment runs at constant speed, no faster than ``speed`` [m/s] nor ``yaw_rate`` [rad/s]
    (rotation by the geodesic angle); the first waypoint is kept as pose 0.
    """
    poses = [waypoints[0]]
    for T_a, T_b in itertools.pairwise(waypoints):
        turn = Rotation.from_matrix(T_b[:3, :3] @ T_a[:3, :3].T).as_rotvec()
        duration = max(np.linalg.norm(T_b[:3, 3] - T_a[:3, 3]) / speed, np.linalg.norm(turn) / yaw_rate)
        for s in np.linspace(0.0, 1.0, max(int(np.ceil(duration / dt)), 1) + 1)[1:]:
            T = np.eye(4)
            T[:3, :3] = Rotation.from_rotvec(s * turn).as_matrix() @ T_a[:3, :3]
            T[:3, 3] = (1 - s) * T_a[:3, 3] + s * T_b[:3, 3]
            poses.append(T)
    return np.array(poses)
