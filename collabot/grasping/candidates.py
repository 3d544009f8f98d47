"""Analytic antipodal grasps along the rim of a flat top (tables, benches, desks), and along thin edges.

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

from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from collabot.errors import ConfigError, StageFailure
from collabot.geometry import invert_transform, make_transform, rotation_from_approach_closing
from collabot.grasping.free_space import SeenFreeSpace
from collabot.grasping.grasp import Candidate, GraspPose
from collabot.grasping.kmedoids import k_medoids
from collabot.grasping.strips import edge_sites, finger_sweeps, strip_pinch
from collabot.objects import FAMILIES
from collabot.perception import PointCloud
from collabot.perception.camera import CameraIntrinsics
from collabot.robots.gripper import GripperModel

EdgeKinds = Literal["rim", "rim_first", "all"]

CONTACT_SUPPORT_RADIUS = 0.012  # [m] cloud points within this radius support a contact
MIN_EDGE_LENGTH = 0.05  # [m] outline edges shorter than this are corner chords
MIN_SLAB_M = 0.005  # [m] the thinnest top whose underside is told apart from the top itself


def generate_edge_candidates(
    cloud: PointCloud,
    T_w_o: np.ndarray,
    gripper: GripperModel,
    num_candidates: int,
    edge_spacing: float,
    finger_depth: float,
    friction: float,
    edges: EdgeKinds = "rim_first",
    cameras: Sequence[tuple[np.ndarray, CameraIntrinsics]] = (),
) -> list[Candidate]:
    """Up to ``num_candidates`` collision-free antipodal edge grasps, spread by k-medoids, all in one view.

    ``edges`` says which edges: ``rim`` the flat top's rim alone; ``rim_first`` the rim, and where
    it gives fewer than K sites (no flat top, or a rim too thick to pinch: crates, bookcases,
    desks), every thin edge the cloud shows (``collabot.grasping.strips``) as well; ``all`` both
    kinds always.

    Validity is judged on the fused cloud (P_CF); the candidates shown to a selector come from the
    single view that sees most of them (P^i_CF = P_CF ∩ P^i_obj, a grasp being seen by a view when
    that view saw the edge where its fingers land), clustered into K medoids and numbered
    counter-clockwise around the object.

    Args:
        cloud: object cloud in the world frame.
        T_w_o: (4, 4) object pose; grasps are returned in the object frame.
        gripper: collision model.
        num_candidates: K.
        edge_spacing: minimum distance between edge sites [m].
        finger_depth: how far inside the edge the grasp origin lies [m].
        friction: μ of the friction-cone check.
        edges: which kinds of edge are sampled.

    Raises:
        StageFailure: ``local_grasp`` when ``edges`` is ``rim`` and no top slab can be found.
    """
    T_o_w = invert_transform(T_w_o)
    try:
        valid = _rim_grasps(cloud, gripper, edge_spacing, finger_depth, friction)
    except StageFailure:
        if edges == "rim":
            raise
        valid = []
    if edges == "all" or (edges == "rim_first" and len(valid) < num_candidates):
        free_space = SeenFreeSpace(cloud.points, cameras) if cameras else None
        valid += _thin_edge_grasps(cloud, T_w_o, gripper, edge_spacing, finger_depth, free_space)
    if not valid:
        return []
    centers = np.array([c for _, _, c, _ in valid])
    seen_by = _views_seeing(cloud, np.array([spot for _, _, _, spot in valid]))
    views = sorted({v for views in seen_by for v in views})
    view = max(views, key=lambda v: (sum(v in s for s in seen_by), -v)) if views else 0
    members = [i for i, s in enumerate(seen_by) if view in s] or list(range(len(valid)))
    medoids, _ = k_medoids(centers[members], num_candidates)
    chosen = [members[m] for m in medoids]
    middle = centers[chosen].mean(axis=0)
    chosen.sort(key=lambda i: np.arctan2(centers[i, 1] - middle[1], centers[i, 0] - middle[0]))
    return [Candidate(label=k + 1, grasp=_in_object_frame(*valid[i][0], T_o_w), edge_margin=valid[i][1],
                      view_id=int(view))
            for k, i in enumerate(chosen)]


# a valid edge grasp in the world frame: ((T_w_g, width, contacts, inward normals), corner margin,
# centre, the spot on the edge a view must have seen)
EdgeGrasp = tuple[tuple[np.ndarray, float, np.ndarray, np.ndarray], float, np.ndarray, np.ndarray]


def _rim_grasps(cloud: PointCloud, gripper: GripperModel, edge_spacing: float, finger_depth: float,
                friction: float) -> list[EdgeGrasp]:
    """Valid pinches along the flat top's rim (world frame, z up)."""
    points, normals = cloud.points, cloud.normals
    z_top, z_bottom, underside_seen = top_slab(points, normals)
    thickness = z_top - z_bottom
    mid = 0.5 * (z_top + z_bottom)
    top_xy = _top_points(points, normals, z_top)
    try:
        ring = top_xy[ConvexHull(top_xy).vertices]
    except (QhullError, ValueError):
        raise StageFailure("local_grasp", f"{len(top_xy)} points on the top: too few to outline it") from None
    corners = _corners(top_xy)
    valid: list[EdgeGrasp] = []
    for edge_xy, n_h in _outline_sites(ring, edge_spacing):
        approach = np.array([-n_h[0], -n_h[1], 0.0])
        center = np.array([edge_xy[0], edge_xy[1], mid]) + finger_depth * approach
        grasp_w = antipodal_pinch(center, approach, points, normals, thickness, gripper, friction,
                                  underside_seen=underside_seen)
        if grasp_w is None:
            continue
        T_w_g, contacts_w, inward_w = grasp_w
        margin = float(np.min(np.linalg.norm(corners - center[:2], axis=1)))
        valid.append(((T_w_g, float(thickness), contacts_w, inward_w), margin, center,
                      center + np.array([0.0, 0.0, thickness / 2])))
    return valid


MIN_SEEN_FREE = 0.7  # of a finger's sweep, the share some camera must have seen free


def _fingers_seen_free(free_space: SeenFreeSpace, center: np.ndarray, approach: np.ndarray, closing: np.ndarray,
                       width: float, finger_depth: float, gripper: GripperModel) -> bool:
    """Whether the cameras saw room for a finger (``collabot.grasping.free_space``): one finger's
    sweep at least, since the far face of a crate's wall or of a bookcase's side is often unseen.
    On three scenes each of crates, desks and bookcases (not the benchmark's) it cut the thin-edge
    candidates whose open gripper meets the true object from 31 of 90 to 11 (requiring both
    fingers left one desk with none)."""
    sweeps = finger_sweeps(center, approach, closing, width, finger_depth, gripper)
    return max(float(np.mean(free_space.free(s))) for s in sweeps) >= MIN_SEEN_FREE


def _thin_edge_grasps(cloud: PointCloud, T_w_o: np.ndarray, gripper: GripperModel, edge_spacing: float,
                      finger_depth: float, free_space: SeenFreeSpace | None = None) -> list[EdgeGrasp]:
    """Valid pinches across every thin edge of the cloud (world frame); the edges are searched in
    the object frame, whose axes the boards of furniture follow."""
    R, t = T_w_o[:3, :3], T_w_o[:3, 3]
    local = cloud.transformed(invert_transform(T_w_o)).points
    valid: list[EdgeGrasp] = []
    for site in edge_sites(local, gripper, edge_spacing, finger_depth):
        center, approach, closing = R @ site.center + t, R @ site.approach, R @ site.closing
        pinch = strip_pinch(center, approach, closing, site.width, cloud.points, gripper)
        if pinch is None:
            continue
        if free_space is not None and not _fingers_seen_free(free_space, center, approach, closing, site.width,
                                                             finger_depth, gripper):
            continue
        T_w_g, contacts_w, inward_w = pinch
        valid.append(((T_w_g, site.width, contacts_w, inward_w), site.margin, center,
                      center - finger_depth * approach))
    return valid


def _in_object_frame(T_w_g: np.ndarray, width: float, contacts_w: np.ndarray, inward_w: np.ndarray,
                     T_o_w: np.ndarray) -> GraspPose:
    return GraspPose(T_o_g=T_o_w @ T_w_g, width=width, contacts=contacts_w @ T_o_w[:3, :3].T + T_o_w[:3, 3],
                     normals=inward_w @ T_o_w[:3, :3].T)


def _views_seeing(cloud: PointCloud, spots: np.ndarray, radius: float = 0.03) -> list[set[int]]:
    """For each (S, 3) spot, the ids of the views whose points lie within ``radius`` of it."""
    tree = cKDTree(cloud.points)
    return [{int(cloud.view_ids[j]) for j in tree.query_ball_point(spot, radius)} for spot in spots]


def top_slab(points: np.ndarray, normals: np.ndarray) -> tuple[float, float, bool]:
    """Heights [m] of the top's upper and lower faces, and whether the lower face was observed.

    Cameras above the top never see its underside; then the lower face is where the rim (the
    side-facing band along the top's outline) ends.
    """
    up = normals[:, 2] > 0.9
    if not np.any(up):
        raise StageFailure("local_grasp", "no upward-facing surface in the object cloud")
    z_top = _dominant_top_height(points[up, 2])
    # the underside lies at least a thin slab below the top: a top point whose estimated normal
    # flipped (fused views disagree on a few) is not an underside, and would make the slab 0 thick
    down = (normals[:, 2] < -0.9) & (points[:, 2] < z_top - MIN_SLAB_M) & (points[:, 2] > z_top - 0.1)
    if np.count_nonzero(down) >= 10:
        return z_top, float(np.median(points[down, 2])), True
    top_xy = _top_points(points, normals, z_top)
    try:  # a noisy cloud can leave too few top points, or all on a line, to outline the top
        outline = top_xy[ConvexHull(top_xy).vertices]
    except (QhullError, ValueError):
        raise StageFailure("local_grasp", f"{len(top_xy)} points on the top: too few to outline it") from None
    rim_z = points[rim_mask(points, outline, z_top, z_top - 0.1), 2]
    if len(rim_z) < 10:
        raise StageFailure("local_grasp", "neither the underside nor the rim of the top is visible")
    return z_top, rim_bottom(rim_z, z_top), False


def rim_bottom(rim_z: np.ndarray, z_top: float, bin_size: float = 0.005, drop: float = 0.3) -> float:
    """Height [m] where the rim's side face ends: going down from the top in 5 mm bands, the first
    band holding under ``drop`` of the fullest band's points. Legs flush with a chair seat's edge
    continue below it as thin columns of few points, so they do not stretch the slab as a low
    percentile of all rim heights would."""
    depth = np.floor((z_top - rim_z) / bin_size).astype(np.int64)
    counts = np.bincount(depth[depth >= 0])
    peak = int(counts.argmax())
    sparse = np.flatnonzero(counts[peak:] < drop * counts.max())
    end = peak + (int(sparse[0]) if len(sparse) else len(counts) - peak)
    return float(z_top - end * bin_size)


def _dominant_top_height(heights: np.ndarray, bin_size: float = 0.01, share: float = 0.25) -> float:
    """Height [m] of the top: the highest 1 cm band of up-facing points holding at least ``share`` of
    the fullest band's count (a few stray up-facing points above it, from a block the segmenter
    left attached or from noise, do not move it), refined as the median of the points within it."""
    bins = np.floor(heights / bin_size).astype(np.int64)
    values, counts = np.unique(bins, return_counts=True)
    band = values[counts >= share * counts.max()].max()
    near = np.abs(bins - band) <= 1
    return float(np.median(heights[near]))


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


# a chair's centre of mass lies at most this fraction of the seat's depth behind the seat's centre
# (the library's chairs: 0.12–0.16; PROTOCOL.md's seat and back ranges)
BACK_SHIFT_LIMIT = 0.18
PEDESTAL_BELOW_M = 0.08  # a desk's points this far below its top are the pedestal's and the legs'
MIN_PEDESTAL_POINTS = 20


def estimate_center_of_mass(cloud: PointCloud, T_w_o: np.ndarray, flat_top: bool = True,
                            depth_from_cloud: bool = False,
                            desk_ranges: Mapping[str, tuple[float, float]] | None = None) -> np.ndarray:
    """(3,) centre of mass in the object frame, estimated from the cloud alone.

    The cloud is taken into the object frame first (p_init is part of the task), so a tilted
    object is judged as an upright one. Horizontal position: for objects with a flat top (tables,
    desks, benches) the centre of the top outline's bounding rectangle in the object frame
    (furniture is near-symmetric under its top; unlike a point or area centroid the rectangle is
    not pulled towards the side the cameras saw best). The rectangle is the object frame's: a
    minimum-area rectangle turns when a corner of the top goes unseen, which put two chairs'
    centres 10.5 and 11.6 cm off (2.8 and 3.9 cm with the object frame's; over Table III's 50
    scenes and the generalisation benchmark's 75 no other estimate moved by more than 8 mm).
    Objects without a flat top: the centre of the cloud's bounding box. Height: the cloud's mean
    height. The selectors use this, not the simulator's true value.

    ``depth_from_cloud`` (chairs, back on −y): the depth (object y) is the voxelled cloud's
    centroid instead, kept between the seat's centre and ``BACK_SHIFT_LIMIT`` of its depth behind
    it. A chair's back puts its centre of mass 5–7 cm behind the seat's centre, and thin boards
    weigh about in proportion to their surface, which the voxelled cloud samples evenly; but the
    back's broad face is seen whole while legs are thin and the seat is seen from above only, so
    the centroid lies behind the true centre (five Chr scenes: 1.3–5.0 cm; in two Chr episodes more
    than 10 cm, which failed the perception check). With the bound the five were 0.7–1.7 cm off; the seat's centre
    alone is 5.6–7.1 cm off.

    ``desk_ranges`` (desks, a drawer pedestal at one end; the task's ranges of the desk family):
    the length (object x) is the centre of mass of the family's model built with what the cloud
    shows (``_desk_length``). The pedestal puts the centre of mass 16–24 cm from the top's centre
    (six benchmark desks), which the outline misses by as much; the voxelled cloud's centroid
    missed it by 4–20 cm there (10–15 cm in three of six, failing the perception check), since the
    cameras see a pedestal's outer faces and seldom its back, bottom or inner side. The depth
    stays the outline's: the cameras see a desk's front, and its centroid lies 7–8 cm in front of
    the true centre.
    """
    R, t = T_w_o[:3, :3], T_w_o[:3, 3]
    points, normals = (cloud.points - t) @ R, cloud.normals @ R
    if not flat_top:
        center = 0.5 * (points[:, :2].min(axis=0) + points[:, :2].max(axis=0))
        return np.array([center[0], center[1], points[:, 2].mean()])
    z_top, _, _ = top_slab(points, normals)
    ring = (top_xy := _top_points(points, normals, z_top))[ConvexHull(top_xy).vertices]
    center = 0.5 * (ring.min(axis=0) + ring.max(axis=0))
    depth = center[1]
    if depth_from_cloud:
        behind = BACK_SHIFT_LIMIT * float(np.ptp(ring[:, 1]))
        depth = float(np.clip(points[:, 1].mean(), center[1] - behind, center[1]))
    length = center[0]
    if desk_ranges is not None:
        length = _desk_length(points, ring, center, z_top, desk_ranges)
    return np.array([length, depth, points[:, 2].mean()])


def _desk_length(points: np.ndarray, ring: np.ndarray, center: np.ndarray, z_top: float,
                 ranges: Mapping[str, tuple[float, float]]) -> float:
    """A desk's centre of mass along its length (object x): its family model's, built with the
    measured top (outline length and depth, height) and pedestal, the rest at mid-range.

    The pedestal is at the end where the points well below the top spread widest along the
    length (5th–95th percentile: a pedestal spans its 0.38–0.45 m, a leg its 4–6 cm; on six
    benchmark desks 0.33–0.44 m against at most 0.06 m), and that spread is its width. A model the
    family cannot build from these (a measurement outside what its checks admit) leaves the
    outline's centre.
    """
    below = points[points[:, 2] < z_top - PEDESTAL_BELOW_M, 0] - center[0]
    spans = [float(np.ptp(np.percentile(x, [5, 95]))) if len(x) >= MIN_PEDESTAL_POINTS else 0.0
             for x in (below[below < 0], below[below > 0])]
    if max(spans) == 0.0:
        return float(center[0])
    params = {key: (low + high) / 2 for key, (low, high) in ranges.items()}
    params.update(top_length_m=float(np.ptp(ring[:, 0])), top_depth_m=float(np.ptp(ring[:, 1])), height_m=z_top,
                  pedestal_width_m=float(np.clip(max(spans), *ranges["pedestal_width_m"])),
                  has_pedestal_right=float(spans[1] > spans[0]))
    try:
        model = FAMILIES["desk"].build(params)
    except ConfigError:
        return float(center[0])
    return float(center[0] + model.center_of_mass[0])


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


def _outline_sites(ring: np.ndarray, spacing: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Points every ``spacing`` [m] along the outline's long edges, with each edge's outward normal."""
    sites = []
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        e = b - a
        length = float(np.linalg.norm(e))
        if length < MIN_EDGE_LENGTH:
            continue
        normal = np.array([e[1], -e[0]]) / length
        count = max(int(length / spacing), 1)
        sites += [(a + e * (k + 0.5) / count, normal) for k in range(count)]
    return sites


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

    With ``underside_seen`` false (cameras above the top never see it) the lower contact is
    inferred: the top is taken as a flat slab of the thickness measured on the rim that was seen,
    so the lower contact lies that far below the observed upper one with its normal straight down.
    The rim below a far edge is often unseen too; requiring it would leave only the edges facing
    the cameras, which rarely admit a balanced set of grasps.
    """
    if thickness >= gripper.stroke:
        return None
    closing = np.array([0.0, 0.0, 1.0])
    contacts = np.array([center + 0.5 * thickness * closing, center - 0.5 * thickness * closing])
    inward = []
    cone = np.cos(np.arctan(friction))
    for contact, sign in zip(contacts, (1.0, -1.0), strict=True):
        if sign < 0 and not underside_seen:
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
