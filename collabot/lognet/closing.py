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


def _turn(poses: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``poses`` (B, 4, 4) with their y axes set to the unit vectors ``y`` (B, 3) and their approaches
    made orthogonal to them (kept as near the old ones as ``y`` allows); a pose whose approach lies
    along its ``y`` is unchanged."""
    approach = poses[:, :3, 0] - np.einsum("bi,bi->b", poses[:, :3, 0], y)[:, None] * y
    norm = np.linalg.norm(approach, axis=1)
    keep = norm >= 1e-6
    turned = poses.copy()
    x = approach[keep] / norm[keep, None]
    turned[keep, :3, 0], turned[keep, :3, 1], turned[keep, :3, 2] = x, y[keep], np.cross(x, y[keep])
    return turned


def _neighbourhoods(centres: np.ndarray, tree: cKDTree, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(B, L) indices of the cloud points within ``radius`` of each centre, padded, and their (B, L) mask."""
    near = tree.query_ball_point(centres, radius, return_sorted=False)
    width = max((len(n) for n in near), default=0)
    index, mask = np.zeros((len(centres), width), dtype=np.int64), np.zeros((len(centres), width), dtype=bool)
    for b, n in enumerate(near):
        index[b, :len(n)], mask[b, :len(n)] = n, True
    return index, mask


def pad_patches(poses: np.ndarray, points: np.ndarray, normals: np.ndarray, tree: cKDTree, gripper: GripperModel,
                square_limit: float, viewpoints: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each pad of each of ``poses`` (B, 4, 4) stops: (B,) whether they hold, (B, 2) levels
    along y (the +y pad's, then the −y pad's, in the pose's frame) and (B, 2, 3) the outward normals
    of the faces there, in the cloud's frame (meaningful where they hold).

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
    nothing is inferred. A pose does not hold when no face is seen, the pads' sweep is empty, or
    the width is below ``MIN_WIDTH``.
    """
    count = len(poses)
    centres, rotations = poses[:, :3, 3], poses[:, :3, :3]
    index, mask = _neighbourhoods(centres, tree, gripper.stroke / 2 + PAD_LENGTH)
    local = np.einsum("bld,bdk->blk", points[index] - centres[:, None], rotations)
    pad = mask & (np.abs(local[..., 0]) < PAD_LENGTH) & (np.abs(local[..., 2]) < PAD_HALF_DEPTH) \
        & (np.abs(local[..., 1]) < gripper.stroke / 2)
    holds = pad.any(axis=1)
    ys, pad_normals = local[..., 1], np.einsum("bld,bdk->blk", normals[index], rotations)  # in the poses' frames
    levels, faces = np.zeros((count, 2)), np.zeros((count, 2, 3))
    seen, behind = np.zeros((count, 2), dtype=bool), np.zeros((count, 2), dtype=bool)
    for side, sign in enumerate((1.0, -1.0)):
        levels[:, side] = sign * np.where(pad, sign * ys, -np.inf).max(axis=1, initial=-np.inf)
        patch = pad & (np.abs(ys - levels[:, side, None]) < PATCH_DEPTH)
        facing = patch & (sign * pad_normals[..., 1] >= RIM_SLOPE)  # a rim's points beside a face are not the face
        chosen = np.where(facing.any(axis=1)[:, None], facing, patch)
        mean = np.einsum("bl,blk->bk", chosen, pad_normals)
        length = np.linalg.norm(mean, axis=1)
        flat = length >= FLAT_PATCH * np.maximum(chosen.sum(axis=1), 1)  # not an edge or a corner: one face
        faces[:, side] = mean / np.maximum(length, 1e-12)[:, None]
        square = sign * faces[:, side, 1]
        seen[:, side] = (square >= square_limit) & flat
        behind[:, side] = ~seen[:, side] & (square <= -RIM_SLOPE)
    holds &= seen.any(axis=1)
    one = holds & (seen.sum(axis=1) == 1)
    if one.any():
        if viewpoints is None or len(viewpoints) == 0:
            holds &= ~one
        else:
            rows = np.flatnonzero(one)
            known = np.where(seen[rows, 0], 0, 1)
            other = 1 - known
            mirrored = behind[rows, other]  # the pad met the seen face's own points: mirror it about the centre
            levels[rows[mirrored], other[mirrored]] = -levels[rows[mirrored], known[mirrored]]
            faces[rows, other] = -faces[rows, known]
            contact = centres[rows] + poses[rows, :3, 1] * levels[rows, other][:, None]
            outward = np.einsum("bij,bj->bi", rotations[rows], faces[rows, other])
            # a camera faces where the inferred face would be: it would have seen it
            visible = (np.einsum("vbi,bi->vb", viewpoints[:, None] - contact[None], outward) > 0.0).any(axis=0)
            holds[rows[visible]] = False
    holds &= levels[:, 0] - levels[:, 1] >= MIN_WIDTH
    return holds, levels, np.einsum("bij,bsj->bsi", rotations, faces)  # faces back to the cloud's frame


def close_on_cloud(T_w_g: np.ndarray, points: np.ndarray, normals: np.ndarray, tree: cKDTree,
                   gripper: GripperModel, friction: float, clearance: GripperClearance | None = None,
                   viewpoints: np.ndarray | None = None) -> list[ClosedGrasp | None]:
    """Each of the poses ``T_w_g`` (B, 4, 4) closed on ``points`` (normals outward, unit), or None
    where it does not hold; all of them at once.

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
    poses = np.array(T_w_g, dtype=float).reshape(-1, 4, 4)
    alive = np.isfinite(poses).all(axis=(1, 2))
    levels, outward = np.zeros((len(poses), 2)), np.zeros((len(poses), 2, 3))
    for step in range(ALIGN_STEPS + 1):
        rows = np.flatnonzero(alive)
        holds, levels[rows], outward[rows] = pad_patches(poses[rows], points, normals, tree, gripper, ALIGN_COS,
                                                         viewpoints)
        alive[rows[~holds]] = False
        rows = rows[holds]
        poses[rows, :3, 3] += poses[rows, :3, 1] * levels[rows].mean(axis=1)[:, None]
        if step < ALIGN_STEPS:
            turned = outward[rows, 0] - outward[rows, 1]
            norm = np.linalg.norm(turned, axis=1)
            square = norm >= 1e-6  # the two faces' normals are not parallel to each other's negative
            alive[rows[~square]] = False
            poses[rows[square]] = _turn(poses[rows[square]], turned[square] / norm[square, None])
    y = poses[:, :3, 1]
    cos_limit = np.cos(CONE_FRACTION * np.arctan(friction))
    alive &= (np.einsum("bi,bi->b", outward[:, 0], y) >= cos_limit) & (-np.einsum("bi,bi->b", outward[:, 1], y)
                                                                         >= cos_limit)
    width = levels[:, 0] - levels[:, 1]
    rows = np.flatnonzero(alive)
    if clearance is not None and len(rows):
        alive[rows[clearance.collides(poses[rows], width[rows] / 2)]] = False
    return [ClosedGrasp(poses[b], float(width[b]), poses[b, :3, 3] + np.outer([0.5, -0.5], y[b]) * width[b],
                        -outward[b]) if alive[b] else None for b in range(len(poses))]
