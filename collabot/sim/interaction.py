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
    arms = points - points.mean(axis=0)
    G = np.zeros((6, 6 * num))
    for i, (x, y, z) in enumerate(arms):
        G[:3, 6 * i:6 * i + 3] = G[3:, 6 * i + 3:6 * i + 6] = np.eye(3)
        G[3:, 6 * i:6 * i + 3] = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]
    return G


def interaction_projector(points: np.ndarray, torque_length_m: float = TORQUE_LENGTH_M) -> np.ndarray:
    """(6N, 6N) projection of the N grippers' stacked wrenches (force; torque about each ``points``
    row) onto their interaction part: I − W⁻¹Gᵀ(GW⁻¹Gᵀ)⁻¹G, W the wrench weighting."""
    G = grasp_matrix(points)
    inverse_weight = np.tile([1.0, 1.0, 1.0, torque_length_m**2, torque_length_m**2, torque_length_m**2],
                             len(points))
    return np.eye(G.shape[1]) - inverse_weight[:, None] * (G.T @ np.linalg.solve((G * inverse_weight) @ G.T, G))


def interaction_wrenches(wrenches: np.ndarray, points: np.ndarray,
                         torque_length_m: float = TORQUE_LENGTH_M) -> np.ndarray:
    """(N, 6) interaction part of the robots' (N, 6) wrenches on the object, each a force [N] and a
    torque [N·m] about that robot's ``points`` row (its grip point, world frame)."""
    return (interaction_projector(points, torque_length_m) @ wrenches.ravel()).reshape(-1, 6)
