"""Collaborative grasp candidates from LoGNet (paper, "Local Grasp Pose Generation" used in the pipeline).

Each camera's share of P_obj is thinned to reference points and LoGNet predicts grasps around
them in that camera's frame, one batch per view; each prediction is closed on the fused cloud
(``collabot.lognet.closing``: kept if the closing line lies within the friction cone of both
contacts' normals, re-centred on its contacts, and the open gripper holds no other cloud point,
P_CF) and kept if it stays above the floor; the survivors seen by the view that sees most of them
are spread into K candidates by k-medoids and numbered counter-clockwise, as the analytic
candidates are.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.spatial import cKDTree

from collabot.geometry import invert_transform
from collabot.grasping.clearance import GripperClearance
from collabot.grasping.grasp import Candidate, GraspPose
from collabot.grasping.kmedoids import k_medoids
from collabot.lognet.closing import PAD_LENGTH, ClosedGrasp, close_on_cloud
from collabot.lognet.model import LoGNet
from collabot.lognet.runtime import predict_world_grasps
from collabot.perception import PointCloud
from collabot.robots.gripper import GripperModel

VIEW_RADIUS = 0.03  # [m] a view sees a grasp when it saw a point this close to a contact
FLOOR_CLEARANCE = 0.01  # [m] the gripper keeps this far above the floor


def thin_reference_points(points: np.ndarray, spacing: float) -> np.ndarray:
    """One reference point per ``spacing`` voxel: the point nearest its voxel's centroid, in voxel order."""
    cells = np.floor(points / spacing).astype(np.int64)
    _, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse)
    centroids = np.stack([np.bincount(inverse, weights=points[:, k]) for k in range(3)], axis=1) / counts[:, None]
    distance = np.linalg.norm(points - centroids[inverse], axis=1)
    order = np.lexsort((distance, inverse))  # by voxel, nearest first within a voxel
    first = order[np.r_[True, inverse[order][1:] != inverse[order][:-1]]]
    return points[first]


def below_floor(T_w_g: np.ndarray, gripper: GripperModel, clearance: float = FLOOR_CLEARANCE) -> np.ndarray:
    """(B,) whether any corner of the open gripper's boxes at poses (B, 4, 4) lies below the floor
    (z = 0) plus ``clearance``.

    The object cloud has no floor in it, so the clearance check alone would accept a leg grasped
    from underneath.
    """
    corners = np.array([[x, y, z] for lower, upper in gripper.boxes()
                        for x in (lower[0], upper[0]) for y in (lower[1], upper[1]) for z in (lower[2], upper[2])])
    heights = np.einsum("ck,bk->bc", corners, T_w_g[:, 2, :3]) + T_w_g[:, 2, 3, None]
    return heights.min(axis=1) < clearance


def edge_support(T_w_g: np.ndarray, width: float, points: np.ndarray, tree: cKDTree, reach: float = 0.1) -> float:
    """How far the grasped material extends on either side of the fingers along the gripper's z [m].

    The smaller of the two extents (capped at ``reach``): the candidates' ``edge_margin``, small
    near a corner or the end of a rail, where a grasp is less stable locally.
    """
    near = np.asarray(tree.query_ball_point(T_w_g[:3, 3], reach + width), dtype=np.int64)
    local = (points[near] - T_w_g[:3, 3]) @ T_w_g[:3, :3]
    band = (np.abs(local[:, 0]) < PAD_LENGTH) & (np.abs(local[:, 1]) <= width / 2 + 0.005)
    if not band.any():
        return 0.0
    z = local[band, 2]
    return float(min(max(z.max(), 0.0), max(-z.min(), 0.0), reach))


def predict_per_view(cloud: PointCloud, model: LoGNet, reference_spacing: float, crop_half_size: float,
                     cameras: Mapping[int, np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """(P, M, 4, 4) world poses: every hypothesis (best score first) at each of P reference points,
    crop by crop as LoGNet was trained.

    A training crop is one camera's view of the object in that camera's frame, so each view's
    points are cropped on their own and handed to the network in their camera's frame (``cameras``:
    view id → T_w_c); the fused cloud serves the closing step. Without cameras (a mesh-sampled
    cloud) the whole cloud is one view in the world frame.
    """
    groups = [(cloud.points[cloud.view_ids == view], T_w_c) for view, T_w_c in sorted(cameras.items())] \
        if cameras else [(cloud.points, None)]
    poses = [np.zeros((0, model.config.hypotheses, 4, 4))]
    for points, T_w_c in groups:
        if len(points) == 0:
            continue
        references = thin_reference_points(points, reference_spacing)
        found = predict_world_grasps(model, points, references, crop_half_size, model.config.num_points, rng,
                                     T_world_cam=T_w_c, every_hypothesis=True)
        poses.append(found)
    return np.concatenate(poses)


def _first_holds(poses: np.ndarray, cloud: PointCloud, tree: cKDTree, gripper: GripperModel, friction: float,
                 clearance: GripperClearance, viewpoints: np.ndarray | None) -> list[ClosedGrasp | None]:
    """Per reference point of (P, M, 4, 4) poses, the first hypothesis (best score first) that closes
    on the cloud above the floor, or None: hypothesis m is closed, all points together, only where
    hypotheses 0..m−1 did not hold."""
    held: list[ClosedGrasp | None] = [None] * len(poses)
    for m in range(poses.shape[1]):
        rows = [p for p in range(len(poses)) if held[p] is None]
        if not rows:
            break
        closed = close_on_cloud(poses[rows, m], cloud.points, cloud.normals, tree, gripper, friction, clearance,
                                viewpoints)
        kept = [(p, c) for p, c in zip(rows, closed, strict=True) if c is not None]
        if kept:
            low = below_floor(np.array([c.pose for _, c in kept]), gripper)
            for (p, c), under in zip(kept, low, strict=True):
                held[p] = None if under else c
    return held


def generate_lognet_candidates(cloud: PointCloud, T_w_o: np.ndarray, model: LoGNet, gripper: GripperModel,
                               num_candidates: int, reference_spacing: float, crop_half_size: float,
                               friction: float, rng: np.random.Generator,
                               cameras: Mapping[int, np.ndarray] | None = None) -> list[Candidate]:
    """Up to ``num_candidates`` LoGNet grasps that close validly on the cloud, spread by k-medoids, in one view.

    Each reference point gives at most one grasp, its best-scored hypothesis that holds (the
    evaluation's closing step).

    ``cameras``: view id → T_w_c of the views the cloud was fused from (``predict_per_view``).
    """
    poses = predict_per_view(cloud, model, reference_spacing, crop_half_size, cameras or {}, rng)
    # faces no camera saw may be inferred (the closing step); a cloud without cameras is complete
    viewpoints = np.array([T_w_c[:3, 3] for T_w_c in cameras.values()]) if cameras else None
    tree = cKDTree(cloud.points)
    clearance = GripperClearance.from_points(cloud.points, 0.005, gripper, rng, face_slope=friction)
    T_o_w = invert_transform(T_w_o)
    valid: list[tuple[GraspPose, np.ndarray, float]] = []
    for closed in _first_holds(poses, cloud, tree, gripper, friction, clearance, viewpoints):
        if closed is None:
            continue
        pose = GraspPose(T_o_g=T_o_w @ closed.pose, width=closed.width,
                         contacts=closed.contacts @ T_o_w[:3, :3].T + T_o_w[:3, 3],
                         normals=closed.inward @ T_o_w[:3, :3].T)
        valid.append((pose, closed.pose[:3, 3], edge_support(closed.pose, closed.width, cloud.points, tree)))
    if not valid:
        return []
    centers = np.array([center for _, center, _ in valid])
    seen_by = [{int(cloud.view_ids[j]) for j in tree.query_ball_point(c, VIEW_RADIUS)} for c in centers]
    views = sorted({v for seen in seen_by for v in seen})
    view = max(views, key=lambda v: (sum(v in s for s in seen_by), -v)) if views else 0
    members = [i for i, seen in enumerate(seen_by) if view in seen] or list(range(len(valid)))
    medoids, _ = k_medoids(centers[members], min(num_candidates, len(members)))
    chosen = [members[m] for m in medoids]
    middle = centers[chosen].mean(axis=0)
    chosen.sort(key=lambda i: np.arctan2(centers[i, 1] - middle[1], centers[i, 0] - middle[0]))
    return [Candidate(label=k + 1, grasp=valid[i][0], edge_margin=valid[i][2], view_id=int(view))
            for k, i in enumerate(chosen)]
