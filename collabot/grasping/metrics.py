"""Grasp metrics from first principles: grasp matrix G, ω, MSV and f_max (paper Eqs. 5–6).

Each grasp contributes two point contacts with Coulomb friction μ. Contact i has position p_i
and inward unit normal n_i in the object frame; its force is written in a local frame
(n_i, t_i1, t_i2), so the friction cone ‖f_t‖ ≤ μ f_n is the same for every contact and the
cvxpy problem stays parametrised (DPP): a new geometry only changes parameter values.

- G (6 × 3m): block i = [R_i; [p_i − c]× R_i] with torques about the centre of mass c [m].
- ω = ‖G e‖₂ with e the stacked cone axes (unit inward normals): the net wrench [N, N·m] of unit
  normal forces at every contact; 0 when the normals cancel in force and torque (Eq. 5).
- MSV = σ_min(G): the smallest singular value of G (units mix N and N·m as in the paper).
- f_max = max_i ‖f_i*‖ / ‖f_g‖ with f* = argmin fᵀf s.t. G f + w_ext = 0 and every f_i in its
  cone; w_ext is gravity on the object (Eq. 6). Rank-deficient G or an infeasible problem is
  reported as a status with f_max = NaN, never as a number.
- Carry-aware f_max (``CarryLoad``, beyond the paper): the largest f_max over the wrenches of the
  carry's accelerations beside gravity. The force problem's optimum is convex in w_ext, so its
  worst case over a box of accelerations is at a corner: the 8 combinations of ±a along two
  horizontal axes and ±α about the vertical. The pads are point contacts without torsional
  friction, as MuJoCo's condim-3 contacts they are simulated with.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import cvxpy as cp
import numpy as np

from collabot.grasping.grasp import GraspPose

GRAVITY = 9.81


@dataclass(frozen=True)
class CarryLoad:
    """The carry's accelerations a grasp set must hold beside gravity (bounds, in the world).

    Attributes:
        acceleration_mps2: horizontal acceleration of the centre of mass [m/s²], any direction.
        angular_acceleration_radps2: about the vertical [rad/s²].
        gyration_radius_m: the object's radius of gyration about the vertical through its centre of
            mass (I_zz = m r²) [m].
    """

    acceleration_mps2: float = 0.0
    angular_acceleration_radps2: float = 0.0
    gyration_radius_m: float = 0.0

    @classmethod
    def bounded(cls, acceleration_mps2: float, angular_acceleration_radps2: float,
                gyration_radius_m: float) -> CarryLoad | None:
        """The load of these bounds, or None when both are 0 (gravity alone)."""
        if not (acceleration_mps2 or angular_acceleration_radps2):
            return None
        return cls(acceleration_mps2, angular_acceleration_radps2, gyration_radius_m)

    def wrenches(self, mass: float, down: np.ndarray) -> list[np.ndarray]:
        """The (6,) external wrenches on the object (gravity and the inertial reactions) to hold,
        about the centre of mass, in the frame ``down`` (unit gravity direction) is written in."""
        gravity = np.concatenate([mass * GRAVITY * down, np.zeros(3)])
        if not (self.acceleration_mps2 or self.angular_acceleration_radps2):
            return [gravity]
        side = np.cross(down, [1.0, 0.0, 0.0] if abs(down[0]) < 0.9 else [0.0, 1.0, 0.0])
        side /= np.linalg.norm(side)
        forward = np.cross(side, down)
        force = mass * self.acceleration_mps2
        torque = mass * self.gyration_radius_m**2 * self.angular_acceleration_radps2
        return [gravity + np.concatenate([force * (sx * forward + sy * side), -sz * torque * down])
                for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)]


@dataclass(frozen=True)
class GraspMetrics:
    """ω (lower is better), MSV (higher), f_max (lower) and the f_max solver status."""

    omega: float
    msv: float
    f_max: float
    status: str


def contact_frames(normals: np.ndarray) -> np.ndarray:
    """(m, 3, 3) rotations whose first column is each inward normal (m, 3)."""
    frames = np.zeros((len(normals), 3, 3))
    for i, n in enumerate(normals):
        n = n / np.linalg.norm(n)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        t1 = np.cross(n, helper)
        t1 /= np.linalg.norm(t1)
        frames[i] = np.column_stack([n, t1, np.cross(n, t1)])
    return frames


def grasp_matrix(points: np.ndarray, normals: np.ndarray, center_of_mass: np.ndarray) -> np.ndarray:
    """(6, 3m) grasp matrix of m contacts, forces in local contact frames, torques about the CoM."""
    frames = contact_frames(normals)
    blocks = []
    for p, R in zip(points, frames, strict=True):
        r = p - center_of_mass
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        blocks.append(np.vstack([R, skew @ R]))
    return np.hstack(blocks)


def omega(G: np.ndarray) -> float:
    """Relaxed force closure ‖G e‖ with e the stacked local cone axes (1, 0, 0) per contact."""
    axes = np.zeros(G.shape[1])
    axes[0::3] = 1.0
    return float(np.linalg.norm(G @ axes))


def min_singular_value(G: np.ndarray) -> float:
    return float(np.linalg.svd(G, compute_uv=False)[-1])


@lru_cache(maxsize=64)
def _force_problem(num_contacts: int, thread: int) -> tuple[cp.Problem, cp.Parameter, cp.Parameter, cp.Parameter,
                                                             cp.Variable]:
    """The DPP contact-force problem for ``num_contacts`` contacts, built once per contact count and thread.

    A cvxpy problem holds its solver's state, which two threads must not share (Clarabel raises
    "Already mutably borrowed"), so each thread of a task runner gets its own.
    """
    G = cp.Parameter((6, 3 * num_contacts), name="G")
    wrench = cp.Parameter(6, name="w_ext")
    mu = cp.Parameter(nonneg=True, name="mu")
    f = cp.Variable(3 * num_contacts, name="f")
    constraints = [G @ f + wrench == 0]
    constraints += [cp.SOC(mu * f[3 * i], f[3 * i + 1:3 * i + 3]) for i in range(num_contacts)]
    problem = cp.Problem(cp.Minimize(cp.sum_squares(f)), constraints)
    return problem, G, wrench, mu, f


def contact_forces(G: np.ndarray, wrench: np.ndarray, friction: float) -> tuple[np.ndarray | None, str]:
    """Minimum-norm contact forces (3m,) balancing ``wrench``, or None with the reason."""
    if np.linalg.matrix_rank(G, tol=1e-9) < 6:
        return None, "rank_deficient"
    problem, G_param, w_param, mu_param, f = _force_problem(G.shape[1] // 3, threading.get_ident())
    G_param.value, w_param.value, mu_param.value = G, wrench, friction
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        return None, "solver_error"
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return None, str(problem.status)
    return np.asarray(f.value), "optimal"


def evaluate_grasps(
    grasps: Sequence[GraspPose], center_of_mass: np.ndarray, mass: float, friction: float,
    gravity_o: np.ndarray | None = None, carry: CarryLoad | None = None,
) -> GraspMetrics:
    """ω, MSV and f_max of a set of two-finger grasps holding an object against gravity (and, with
    ``carry``, the carry's accelerations: the worst f_max over them).

    Args:
        grasps: grasps in the object frame (their contacts and inward normals are used).
        center_of_mass: (3,) in the object frame [m].
        mass: object mass [kg].
        friction: Coulomb μ of every contact.
        gravity_o: (3,) unit gravity direction in the object frame (default −z).
        carry: the carry's acceleration bounds (default: gravity alone, the paper's f_max).
    """
    points = np.concatenate([g.contacts for g in grasps])
    normals = np.concatenate([g.normals for g in grasps])
    G = grasp_matrix(points, normals, center_of_mass)
    down = np.array([0.0, 0.0, -1.0]) if gravity_o is None else gravity_o / np.linalg.norm(gravity_o)
    weight = mass * GRAVITY
    f_max, status = 0.0, "optimal"
    for wrench in (carry or CarryLoad()).wrenches(mass, down):
        forces, status = contact_forces(G, wrench, friction)
        if forces is None:
            f_max = float("nan")
            break
        f_max = max(f_max, float(np.max(np.linalg.norm(forces.reshape(-1, 3), axis=1)) / weight))
    return GraspMetrics(omega(G), min_singular_value(G), f_max, status)
