"""Analytic antipodal grasps along the rim of a flat top (tables, benches, desks).

Geometry only, no learning: the top is found from the cloud's up-facing points, its outline is
their convex hull, and its rim is the band of points just below the top along that outline
(found by position, not by normals, which blur across a 3 cm edge). Each rim site gives a grasp
that approaches horizontally inwards, normal to the nearest outline edge, and closes vertically
across the slab, so the lower finger carries the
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
MIN_EDGE_LENGTH = 0.05  # [m] outline edges shorter than this are corner chords
RIM_SUPPORT_RADIUS = 0.045  # [m] rim points this close (horizontally) support an unseen lower contact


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
    z_top, z_bottom, underside_seen = _top_slab(points, normals)
    thickness = z_top - z_bottom
    mid = 0.5 * (z_top + z_bottom)
    top_xy = _top_points(points, normals, z_top)
    ring = top_xy[ConvexHull(top_xy).vertices]
    rim = rim_mask(points, ring, z_top, z_bottom)
    corners = _corners(top_xy)
    sites = _spaced(np.flatnonzero(rim), points, edge_spacing)
    T_o_w = invert_transform(T_w_o)
    valid: list[tuple[GraspPose, float, np.ndarray]] = []
    for index in sites:
        edge_xy, n_h = _nearest_edge(ring, points[index, :2])
        approach = np.array([-n_h[0], -n_h[1], 0.0])
        center = np.array([edge_xy[0], edge_xy[1], mid]) + finger_depth * approach
        grasp_w = antipodal_pinch(center, approach, points, normals, thickness, gripper, friction,
                                  underside_seen=underside_seen)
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


def _top_slab(points: np.ndarray, normals: np.ndarray) -> tuple[float, float, bool]:
    """Heights [m] of the top's upper and lower faces, and whether the lower face was observed.

    Cameras above the top never see its underside; then the lower face is where the rim (the
    side-facing band along the top's outline) ends.
    """
    up = normals[:, 2] > 0.9
    if not np.any(up):
        raise StageFailure("local_grasp", "no upward-facing surface in the object cloud")
    z_top = float(np.median(points[up & (points[:, 2] > points[up, 2].max() - 0.02), 2]))
    down = (normals[:, 2] < -0.9) & (points[:, 2] < z_top) & (points[:, 2] > z_top - 0.1)
    if np.count_nonzero(down) >= 10:
        return z_top, float(np.median(points[down, 2])), True
    top_xy = _top_points(points, normals, z_top)
    rim_z = points[rim_mask(points, top_xy[ConvexHull(top_xy).vertices], z_top, z_top - 0.1), 2]
    if len(rim_z) < 10:
        raise StageFailure("local_grasp", "neither the underside nor the rim of the top is visible")
    return z_top, float(np.percentile(rim_z, 3)), False


def _top_points(points: np.ndarray, normals: np.ndarray, z_top: float) -> np.ndarray:
    """(M, 2) horizontal positions of the up-facing points on the top surface."""
    return points[(normals[:, 2] > 0.9) & (np.abs(points[:, 2] - z_top) < 0.01), :2]


def rim_mask(points: np.ndarray, ring: np.ndarray, z_top: float, z_low: float, band: float = 0.02) -> np.ndarray:
    """Points within ``band`` [m] of the outline ``ring`` (CCW hull), above ``z_low`` and just below the top."""
    near = _outline_distance(points[:, :2], ring) < band
    return near & (points[:, 2] < z_top - 0.004) & (points[:, 2] > z_low)


def _outline_distance(xy: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Distance [m] of (M, 2) points to the boundary of a convex outline (CCW vertices)."""
    edges = np.roll(ring, -1, axis=0) - ring
    best = np.full(len(xy), np.inf)
    for a, e in zip(ring, edges, strict=True):
        t = np.clip(((xy - a) @ e) / (e @ e), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(xy - (a + t[:, None] * e), axis=1))
    return best


def _nearest_edge(ring: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point of the outline nearest to ``xy`` (2,) and that edge's outward unit normal (2,).

    Short hull edges (the chords a sampled outline cuts across corners) are skipped: their normals
    point diagonally out of the corner, not across the edge a gripper would pinch.
    """
    edges = np.roll(ring, -1, axis=0) - ring
    long_edges = np.linalg.norm(edges, axis=1) >= MIN_EDGE_LENGTH
    if np.any(long_edges):
        ring, edges = ring[long_edges], edges[long_edges]
    t = np.clip(np.einsum("ij,ij->i", xy - ring, edges) / np.einsum("ij,ij->i", edges, edges), 0.0, 1.0)
    feet = ring + t[:, None] * edges
    nearest = int(np.argmin(np.linalg.norm(xy - feet, axis=1)))
    e = edges[nearest]
    return feet[nearest], np.array([e[1], -e[0]]) / np.linalg.norm(e)


def estimate_center_of_mass(cloud: PointCloud, T_w_o: np.ndarray) -> np.ndarray:
    """(3,) centre of mass in the object frame, estimated from the cloud alone.

    Horizontal position: the centre of the top outline's minimum-area bounding rectangle
    (furniture is near-symmetric under its top; unlike a point or area centroid the rectangle
    is not pulled towards the side the cameras saw best); height: the cloud's mean height. The
    selectors use this, not the simulator's true value.
    """
    points, normals = cloud.points, cloud.normals
    z_top, _, _ = _top_slab(points, normals)
    ring = (top_xy := _top_points(points, normals, z_top))[ConvexHull(top_xy).vertices]
    best_area, center = np.inf, ring.mean(axis=0)
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        u = (b - a) / max(np.linalg.norm(b - a), 1e-12)
        v = np.array([-u[1], u[0]])
        pu, pv = ring @ u, ring @ v
        area = np.ptp(pu) * np.ptp(pv)
        if area < best_area:
            best_area = area
            center = u * (pu.max() + pu.min()) / 2 + v * (pv.max() + pv.min()) / 2
    com_w = np.array([center[0], center[1], points[:, 2].mean()])
    T_o_w = invert_transform(T_w_o)
    return T_o_w[:3, :3] @ com_w + T_o_w[:3, 3]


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
    underside_seen: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Grasp pose, contacts and inward normals (world frame) if the vertical pinch at ``center`` is valid.

    With ``underside_seen`` false the lower contact is supported by the observed rim below the
    grasp's mid-plane instead, and its surface normal is taken as straight down (a flat slab).
    """
    if thickness >= gripper.stroke:
        return None
    closing = np.array([0.0, 0.0, 1.0])
    contacts = np.array([center + 0.5 * thickness * closing, center - 0.5 * thickness * closing])
    inward = []
    cone = np.cos(np.arctan(friction))
    for contact, sign in zip(contacts, (1.0, -1.0), strict=True):
        if sign < 0 and not underside_seen:
            rim = (points[:, 2] < center[2]) & (points[:, 2] > contact[2] - 0.005)
            if not np.any(rim & (np.linalg.norm(points[:, :2] - contact[:2], axis=1) < RIM_SUPPORT_RADIUS)):
                return None
            inward.append(np.array([0.0, 0.0, 1.0]))
            continue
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
