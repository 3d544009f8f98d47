"""LoGNet's inference-time closing step: the predicted fingers closed on the observed cloud.

A network's pose is a few millimetres to a few degrees off; a gripper closing there does not stop
where the pose says but where its pads first meet the surface. The step simulates that on the
cloud the robot saw: each pad stops at the first cloud points in its path, the gripper turns
square to the two flat faces its pads met and centres on them, and the grasp is kept only if the
closing line lies inside ``CONE_FRACTION`` of the friction cone of both faces' (estimated,
inward) normals and the open gripper holds no cloud point. The approach stays the predicted one,
made orthogonal to the new closing line. A face no camera could have seen is inferred (see
``pad_patches``). Nothing here looks at the true mesh: it is part of inference, used by the
episode's candidates and reported as its own row of LoGNet's evaluation.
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
RIM_SLOPE = 0.3  # |n · closing line| below this: the contact's normal is a rim's, across the closing line
PATCH_DEPTH = 0.003  # [m] pad points this close to a pad's first contact level form the patch it meets
ALIGN_STEPS = 2  # times the pose turns square to the patches its pads met
CONE_FRACTION = 0.7  # of the friction cone's half-angle the closing line may use: normals seen are noisy
FLAT_PATCH = 0.97  # a patch's normals' mean resultant length at least this (two faces 28° apart, half each: 0.97)
ALIGN_COS = 0.5  # a pad settles on a face tilted up to 60° from square (the friction cone is checked after)


@dataclass(frozen=True)
class ClosedGrasp:
    """A pose closed on the cloud.

    Attributes:
        pose: (4, 4) gripper pose, origin at the contacts' midpoint, y along the closing line.
        width: distance between the contacts [m].
        contacts: (2, 3) where the +y and −y fingers stop, on the closing line.
        inward: (2, 3) unit inward normals at the contacts (the patch each pad meets).
    """

    pose: np.ndarray
    width: float
    contacts: np.ndarray
    inward: np.ndarray


def _turn(pose: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``pose`` with its y axis set to the unit vector ``y`` and its approach made orthogonal to it
    (kept as near the old one as ``y`` allows); unchanged when the approach lies along ``y``."""
    approach = pose[:3, 0] - (pose[:3, 0] @ y) * y
    norm = np.linalg.norm(approach)
    if norm < 1e-6:
        return pose
    turned = pose.copy()
    turned[:3, 0] = approach / norm
    turned[:3, 1] = y
    turned[:3, 2] = np.cross(turned[:3, 0], y)
    return turned


def pad_patches(pose: np.ndarray, points: np.ndarray, normals: np.ndarray, tree: cKDTree, gripper: GripperModel,
                square_limit: float, viewpoints: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    """Where each pad of ``pose`` stops: (2,) levels along y (the +y pad's, then the −y pad's, in
    the pose's frame) and (2, 3) the outward normals of the faces there; None when they do not hold.

    A pad stops at the first points in its path (the extreme y among the points in the pads'
    sweep); the face there has the mean normal of the points within ``PATCH_DEPTH`` of that level
    that face the pad (a rim's points along the face's edge left out). A flat face (normals'
    mean resultant length at least ``FLAT_PATCH``: not an edge or a corner, where a pad would not
    settle and the normal seen is a blend of two faces) roughly square to the pad (its normal's
    cosine with ±y at least ``square_limit``) is a seen face.

    With one face seen, the other may be inferred, its normal opposite the seen face's, where no
    camera (``viewpoints``, (V, 3) positions) could have seen it: behind a rim edge (the pad's
    first points have a normal across y) at that edge's level; or, when the pad met nothing but
    the seen face's own points (their normal faces away from it), at the seen face mirrored about
    the predicted centre, the network's width being the only evidence left. No ``viewpoints``:
    nothing is inferred. None when no face is seen, the pads' sweep is empty, or the width is
    below ``MIN_WIDTH``.
    """
    near = np.asarray(tree.query_ball_point(pose[:3, 3], gripper.stroke / 2 + PAD_LENGTH), dtype=np.int64)
    if len(near) == 0:
        return None
    local = (points[near] - pose[:3, 3]) @ pose[:3, :3]
    pad = (np.abs(local[:, 0]) < PAD_LENGTH) & (np.abs(local[:, 2]) < PAD_HALF_DEPTH) \
        & (np.abs(local[:, 1]) < gripper.stroke / 2)
    if not pad.any():
        return None
    ys, pad_normals = local[pad, 1], normals[near[pad]] @ pose[:3, :3]  # normals in the pose's frame
    levels, faces, kinds = np.zeros(2), np.zeros((2, 3)), ["", ""]
    for side, sign in enumerate((1.0, -1.0)):
        levels[side] = sign * np.max(sign * ys)
        patch = np.abs(ys - levels[side]) < PATCH_DEPTH
        facing = patch & (sign * pad_normals[:, 1] >= RIM_SLOPE)  # a rim's points beside a face are not the face
        chosen = pad_normals[facing if facing.any() else patch]
        mean = chosen.sum(axis=0)
        flat = np.linalg.norm(mean) / len(chosen) >= FLAT_PATCH  # not an edge or a corner: one face
        faces[side] = mean / max(np.linalg.norm(mean), 1e-12)
        square = sign * faces[side][1]
        kinds[side] = "seen" if square >= square_limit and flat else "behind" if square <= -RIM_SLOPE else "rim"
    seen = [side for side in (0, 1) if kinds[side] == "seen"]
    if len(seen) == 0:
        return None
    if len(seen) == 1:
        if viewpoints is None or len(viewpoints) == 0:
            return None
        other = 1 - seen[0]
        if kinds[other] == "behind":  # the pad met the seen face's own points: mirror it about the centre
            levels[other] = -levels[seen[0]]
        faces[other] = -faces[seen[0]]
        contact = pose[:3, 3] + pose[:3, 1] * levels[other]
        if np.any((viewpoints - contact) @ (pose[:3, :3] @ faces[other]) > 0.0):
            return None  # a camera faces where the inferred face would be: it would have seen it
    if levels[0] - levels[1] < MIN_WIDTH:
        return None
    return levels, faces @ pose[:3, :3].T  # back to the cloud's frame


def close_on_cloud(T_w_g: np.ndarray, points: np.ndarray, normals: np.ndarray, tree: cKDTree,
                   gripper: GripperModel, friction: float, clearance: GripperClearance | None = None,
                   viewpoints: np.ndarray | None = None) -> ClosedGrasp | None:
    """``T_w_g`` closed on ``points`` (normals outward, unit), or None when it does not hold.

    The fingers close along the pose's y; each pad stops at the first points in its path
    (``pad_patches``), and the pose turns so that its closing line is square to the two faces it
    met and slides to centre on them: ``ALIGN_STEPS`` times, as pads settling on a surface would.
    None when a pad meets nothing it can hold, a face's inward normal leaves ``CONE_FRACTION`` of
    the friction cone about the final closing line (μ = ``friction``), or, given ``clearance``,
    the open gripper at the final pose holds a cloud point.

    ``viewpoints``: (V, 3) positions of the cameras the cloud was seen from. A view of a board, a
    table top or a seat shows one face and the rim, never the face opposite; a pad then stops on
    the rim's far edge, whose normal (the rim's) is across the closing line (within ``RIM_SLOPE``
    of perpendicular), or meets nothing but the seen face's own points. The face it would meet is
    then inferred where no camera could have seen it (``pad_patches``), as the analytic sampler
    infers a slab's underside from its rim. None (a complete cloud, e.g. sampled on a mesh): both
    faces must be seen.
    """
    pose = np.array(T_w_g, dtype=float)
    cos_limit = np.cos(CONE_FRACTION * np.arctan(friction))
    for step in range(ALIGN_STEPS + 1):
        met = pad_patches(pose, points, normals, tree, gripper, ALIGN_COS, viewpoints)
        if met is None:
            return None
        levels, outward = met
        pose[:3, 3] += pose[:3, 1] * levels.mean()
        if step < ALIGN_STEPS:
            turned = outward[0] - outward[1]
            if np.linalg.norm(turned) < 1e-6:
                return None
            pose = _turn(pose, turned / np.linalg.norm(turned))
    y = pose[:3, 1]
    if outward[0] @ y < cos_limit or -(outward[1] @ y) < cos_limit:
        return None
    width = float(levels[0] - levels[1])
    if clearance is not None and clearance.collides(pose[None], np.array([width / 2]))[0]:
        return None
    contacts = pose[:3, 3] + np.outer([0.5, -0.5], y) * width
    return ClosedGrasp(pose, width, contacts, -outward)
