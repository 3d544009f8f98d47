"""LoGNet's inference-time closing step: the predicted fingers closed on the observed cloud.

A network's pose is a few millimetres to a few degrees off; a gripper closing there does not stop
where the pose says but where its pads first meet the surface. The step simulates that on the
cloud the robot saw: each finger stops at the outermost cloud point in its pad's path, the closing
line becomes the line through those two contacts, and the grasp is kept only if that line lies
inside the friction cone of both contacts' (estimated, inward) normals and the open gripper holds
no cloud point. The kept pose is re-centred on its contacts with the predicted approach made
orthogonal to the new closing line. Nothing here looks at the true mesh: it is part of inference,
used by the episode's candidates and reported as its own row of LoGNet's evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from collabot.grasping.clearance import GripperClearance
from collabot.robots.gripper import GripperModel

PAD_HALF_DEPTH = 0.012  # [m] half the finger pad along the gripper z axis
PAD_LENGTH = 0.02  # [m] pad extent along the approach on either side of the grasp centre
MIN_WIDTH = 0.004  # [m] contacts closer than this are one surface, not two


@dataclass(frozen=True)
class ClosedGrasp:
    """A pose closed on the cloud.

    Attributes:
        pose: (4, 4) gripper pose, origin at the contacts' midpoint, y along the closing line.
        width: distance between the contacts [m].
        contacts: (2, 3) where the +y and −y fingers stop.
        index: (2,) their rows in the cloud.
        inward: (2, 3) unit inward normals at the contacts.
    """

    pose: np.ndarray
    width: float
    contacts: np.ndarray
    index: np.ndarray
    inward: np.ndarray


def pad_contacts(T_w_g: np.ndarray, points: np.ndarray, tree: cKDTree, gripper: GripperModel,
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """Contacts (2, 3) and their indices where the two fingers of pose ``T_w_g`` meet the cloud, or None."""
    near = np.asarray(tree.query_ball_point(T_w_g[:3, 3], gripper.stroke / 2 + 0.01), dtype=np.int64)
    if len(near) == 0:
        return None
    local = (points[near] - T_w_g[:3, 3]) @ T_w_g[:3, :3]
    pad = (np.abs(local[:, 0]) < PAD_LENGTH) & (np.abs(local[:, 2]) < PAD_HALF_DEPTH) \
        & (np.abs(local[:, 1]) < gripper.stroke / 2)
    if not pad.any():
        return None
    ys = local[pad, 1]
    upper, lower = int(np.argmax(ys)), int(np.argmin(ys))
    if ys[upper] - ys[lower] < MIN_WIDTH:
        return None
    index = near[pad][[upper, lower]]
    return points[index], index


def close_on_cloud(T_w_g: np.ndarray, points: np.ndarray, normals: np.ndarray, tree: cKDTree,
                   gripper: GripperModel, friction: float, clearance: GripperClearance | None = None,
                   ) -> ClosedGrasp | None:
    """``T_w_g`` closed on ``points`` (normals outward, unit), or None when it does not hold.

    None when a pad meets nothing, the closing line leaves either contact's friction cone (μ =
    ``friction``), or, given ``clearance``, the open gripper at the new pose holds a cloud point.
    """
    met = pad_contacts(T_w_g, points, tree, gripper)
    if met is None:
        return None
    contacts, index = met
    y = contacts[0] - contacts[1]
    width = float(np.linalg.norm(y))
    y /= width
    inward = -normals[index]
    cos_limit = np.cos(np.arctan(friction))
    # the +y finger pushes along −y, the other along +y: each within the cone of its contact's inward normal
    if inward[0] @ -y < cos_limit or inward[1] @ y < cos_limit:
        return None
    pose = np.array(T_w_g, dtype=float)
    approach = pose[:3, 0] - (pose[:3, 0] @ y) * y  # the predicted approach, orthogonal to the closing line
    norm = np.linalg.norm(approach)
    if norm < 1e-6:
        return None
    pose[:3, 0] = approach / norm
    pose[:3, 1] = y
    pose[:3, 2] = np.cross(pose[:3, 0], y)
    pose[:3, 3] = contacts.mean(axis=0)
    if clearance is not None and clearance.collides(pose[None], np.array([width / 2]))[0]:
        return None
    return ClosedGrasp(pose, width, contacts, index, inward)
