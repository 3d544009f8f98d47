"""Analytic antipodal grasps along the rim of a flat top (tables, benches, desks).

Geometry only, no learning: the top slab is found from the cloud's up- and down-facing points,
its rim from the side-facing points between them. Each rim site gives a grasp that approaches
horizontally inwards and closes vertically across the slab, so the lower finger carries the
weight by normal force. A site is kept only if both contacts are supported by the cloud, their
normals lie inside the friction cone about the closing axis, the slab fits the stroke, and the
open gripper collides with no point of the cloud.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from collabot.errors import StageFailure
from collabot.geometry import invert_transform, make_transform, rotation_from_approach_closing
from collabot.grasping.grasp import Candidate, GraspPose
from collabot.grasping.gripper import GripperModel
from collabot.perception import PointCloud

CONTACT_SUPPORT_RADIUS = 0.012  # [m] cloud points within this radius support a contact


def generate_edge_candidates(
    cloud: PointCloud,
    T_w_o: np.ndarray,
    gripper: GripperModel,
    num_candidates: int,
    edge_spacing: float,
    finger_depth: float,
    friction: float,
) -> list[Candidate]:
    """Up to ``num_candidates`` collision-free antipodal rim grasps, well spread (farthest points).

    Args:
        cloud: object cloud in the world frame.
        T_w_o: (4, 4) object pose; grasps are returned in the object frame.
        gripper: collision model.
        num_candidates: K.
        edge_spacing: minimum distance between rim sites [m].
        finger_depth: how far inside the rim the grasp origin lies [m].
        friction: μ of the friction-cone check.

    Raises:
        StageFailure: ``local_grasp`` when no top slab can be found in the cloud.
    """
    points, normals = cloud.points, cloud.normals
    z_top, z_bottom = _top_slab(points, normals)
    thickness = z_top - z_bottom
    mid = 0.5 * (z_top + z_bottom)
    rim = (np.abs(normals[:, 2]) < 0.2) & (points[:, 2] > z_bottom) & (points[:, 2] < z_top)
    top_xy = points[(normals[:, 2] > 0.9) & (np.abs(points[:, 2] - z_top) < 0.01), :2]
    corners = _corners(top_xy)
    sites = _spaced(np.flatnonzero(rim), points, edge_spacing)
    T_o_w = invert_transform(T_w_o)
    valid: list[tuple[GraspPose, float, np.ndarray]] = []
    for index in sites:
        n_h = normals[index, :2] / max(np.linalg.norm(normals[index, :2]), 1e-9)
        approach = np.array([-n_h[0], -n_h[1], 0.0])
        center = np.array([points[index, 0], points[index, 1], mid]) + finger_depth * approach
        grasp_w = antipodal_pinch(center, approach, points, normals, thickness, gripper, friction)
        if grasp_w is None:
            continue
        T_w_g, contacts_w, inward_w = grasp_w
        margin = float(np.min(np.linalg.norm(corners - center[:2], axis=1)))
        pose = GraspPose(
            T_o_g=T_o_w @ T_w_g,
            width=float(thickness),
            contacts=contacts_w @ T_o_w[:3, :3].T + T_o_w[:3, 3],
            normals=inward_w @ T_o_w[:3, :3].T,
        )
        valid.append((pose, margin, center))
    chosen = _farthest_points(np.array([c for _, _, c in valid]).reshape(-1, 3), num_candidates)
    return [Candidate(label=k + 1, grasp=valid[i][0], edge_margin=valid[i][1]) for k, i in enumerate(chosen)]


def _top_slab(points: np.ndarray, normals: np.ndarray) -> tuple[float, float]:
    """Heights [m] of the top's upper and lower faces."""
    up = normals[:, 2] > 0.9
    if not np.any(up):
        raise StageFailure("local_grasp", "no upward-facing surface in the object cloud")
    z_top = float(np.median(points[up & (points[:, 2] > points[up, 2].max() - 0.02), 2]))
    down = (normals[:, 2] < -0.9) & (points[:, 2] < z_top) & (points[:, 2] > z_top - 0.1)
    if not np.any(down):
        raise StageFailure("local_grasp", "the top has no visible underside within 10 cm")
    return z_top, float(np.median(points[down, 2]))


def _corners(xy: np.ndarray, min_turn_deg: float = 30.0) -> np.ndarray:
    """Corners of the top's outline: convex-hull vertices where the outline turns sharply."""
    ring = xy[ConvexHull(xy).vertices]
    incoming = ring - np.roll(ring, 1, axis=0)
    outgoing = np.roll(ring, -1, axis=0) - ring
    heading_in = np.arctan2(incoming[:, 1], incoming[:, 0])
    heading_out = np.arctan2(outgoing[:, 1], outgoing[:, 0])
    turn = np.abs((heading_out - heading_in + np.pi) % (2 * np.pi) - np.pi)
    sharp = turn > np.deg2rad(min_turn_deg)
    return ring[sharp] if np.any(sharp) else ring


def _spaced(indices: np.ndarray, points: np.ndarray, spacing: float) -> list[int]:
    """Greedy subset of ``indices`` whose points are at least ``spacing`` apart (deterministic order)."""
    kept: list[int] = []
    for i in indices:
        if all(np.linalg.norm(points[i] - points[j]) >= spacing for j in kept):
            kept.append(int(i))
    return kept


def antipodal_pinch(
    center: np.ndarray,
    approach: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    thickness: float,
    gripper: GripperModel,
    friction: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Grasp pose, contacts and inward normals (world frame) if the vertical pinch at ``center`` is valid."""
    if thickness >= gripper.stroke:
        return None
    closing = np.array([0.0, 0.0, 1.0])
    contacts = np.array([center + 0.5 * thickness * closing, center - 0.5 * thickness * closing])
    inward = []
    cone = np.cos(np.arctan(friction))
    for contact, sign in zip(contacts, (1.0, -1.0), strict=True):
        near = np.linalg.norm(points - contact, axis=1) < CONTACT_SUPPORT_RADIUS
        facing = near & (sign * normals[:, 2] > 0.5)
        if not np.any(facing):
            return None
        outward = normals[facing].mean(axis=0)
        outward /= np.linalg.norm(outward)
        # the finger pushes along -outward; it must lie inside the friction cone about the closing axis
        if abs(outward @ closing) < cone:
            return None
        inward.append(-outward)
    T_w_g = make_transform(rotation_from_approach_closing(approach, closing), center)
    local = (points - center) @ T_w_g[:3, :3]
    if gripper.collides(local):
        return None
    return T_w_g, contacts, np.array(inward)


def _farthest_points(centers: np.ndarray, count: int) -> list[int]:
    """Farthest-point order over grasp centres, starting from the one farthest from their mean."""
    if len(centers) == 0:
        return []
    chosen = [int(np.argmax(np.linalg.norm(centers - centers.mean(axis=0), axis=1)))]
    distance = np.linalg.norm(centers - centers[chosen[0]], axis=1)
    while len(chosen) < min(count, len(centers)):
        nxt = int(np.argmax(distance))
        chosen.append(nxt)
        distance = np.minimum(distance, np.linalg.norm(centers - centers[nxt], axis=1))
    return chosen
