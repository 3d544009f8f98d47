"""The interaction wrench: the part of the grippers' wrenches on a held object that moves it nowhere.

The grasp matrix G maps the grippers' wrenches (each force with its torque about the robot's own
grip point) to the net wrench on the object. Whatever lies in G's null space does no work on the
object: it is the squeeze, twist or tug the closed chain exerts through it. Which part of a
reading is "load" and which "interaction" depends on the split of the net wrench one calls even;
here it is the split that costs least when a torque at a wrist costs like a force at a lever of
``TORQUE_LENGTH_M`` (the weighted minimum-norm solution of G w = net). A pinch grasp carries
forces far better than torques, so the lever rule's uneven lift (the robot nearer the centre of
mass carrying more, every wrist free of torque) counts as load, not as interaction, while a robot
lifting more than the lever rule says, a squeeze or a twist counts in full.
"""

from __future__ import annotations

import numpy as np

TORQUE_LENGTH_M = 0.1


def grasp_matrix(points: np.ndarray) -> np.ndarray:
    """(6, 6N) map from the N grippers' wrenches (force; torque about each ``points`` row) to the
    net wrench about the points' centroid."""
    num = len(points)
    blocks = np.zeros((6, num, 6))  # G's columns robot by robot: [I 0; [r_i]× I]
    blocks[:3, :, :3] = blocks[3:, :, 3:] = np.eye(3)[:, None, :]
    blocks[3:, :, :3] = skew_matrices(points - points.mean(axis=0)).transpose(1, 0, 2)
    return blocks.reshape(6, 6 * num)


def skew_matrices(vectors: np.ndarray) -> np.ndarray:
    """(N, 3, 3) the matrices of ``v ×`` for (N, 3) vectors."""
    x, y, z = vectors.T
    out = np.zeros((len(vectors), 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -z, y, -x
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = z, -y, x
    return out


def block_diagonal(blocks: np.ndarray) -> np.ndarray:
    """The (N·a, N·b) block-diagonal matrix of (N, a, b) ``blocks``."""
    num, rows, cols = blocks.shape
    out = np.zeros((num, rows, num, cols))
    out[np.arange(num), :, np.arange(num), :] = blocks
    return out.reshape(num * rows, num * cols)


def interaction_projector(points: np.ndarray, torque_length_m: float = TORQUE_LENGTH_M) -> np.ndarray:
    """(6N, 6N) projection of the N grippers' stacked wrenches (force; torque about each ``points``
    row) onto their interaction part: I − W⁻¹Gᵀ(GW⁻¹Gᵀ)⁻¹G, W the wrench weighting."""
    G = grasp_matrix(points)
    weighted = G * np.tile([1.0, 1.0, 1.0, torque_length_m**2, torque_length_m**2, torque_length_m**2], len(points))
    return np.eye(G.shape[1]) - weighted.T @ np.linalg.solve(weighted @ G.T, G)


def interaction_wrenches(wrenches: np.ndarray, points: np.ndarray,
                         torque_length_m: float = TORQUE_LENGTH_M) -> np.ndarray:
    """(N, 6) interaction part of the robots' (N, 6) wrenches on the object, each a force [N] and a
    torque [N·m] about that robot's ``points`` row (its grip point, world frame)."""
    return (interaction_projector(points, torque_length_m) @ wrenches.ravel()).reshape(-1, 6)
